# Two choice points with a wait for an event in between: a policy switched while waiting
# governs the second choice only.
plan: choices
outcomes: {goal: [done]}
steps:
  - choice: first
    options: [left, right]
  - wait: goOn
  - choice: second
    options: [up, down]
