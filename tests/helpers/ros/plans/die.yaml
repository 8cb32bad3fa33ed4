# The server dies in the middle of the goal: the action fails, the plan goes on.
plan: die
outcomes: {goal: [recovered], fail: [unexpected]}
steps:
  - action: fibDie
    on_fail: [{goal: recovered}]
  - fail: unexpected
