# Roams the gallery until closing time, lights blinking while it moves; greets whoever it
# meets by running greeter.yaml (beside this file) as a sub-plan.
#   pnpy dry-run plans/examples/patrol.yaml --steps 60 --condition closing=30-99
plan: patrol
description: Patrol between two poses, greet visitors, dock at closing time.
conditions: [closing, personHere]

steps:
  - while: not closing
    do:
      - parallel:
          - - action: gotoPose
              params: {x: 1, y: 2}
            - action: gotoPose
              params: {x: 4, y: 2}
          - - action: lights
              params: {mode: blink}
      - if: personHere
        then:
          - subplan: greeter        # runs greeter.yaml; its goal is greeter.finished
            on_fail: []             # declined, nobody, lost: just go on patrolling
  - action: gotoPose
    name: gotoDock                  # a name of its own instead of gotoPose_0_0
    params: {x: 0, y: 0}
  - goal: docked
