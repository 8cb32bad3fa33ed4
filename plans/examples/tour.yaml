# A guided tour in the shape of the museum deployment (paper, Table I): one definition,
# one plan per tour, the exhibits of each tour in tour.data.yaml.
#   pnpy dry-run plans/examples/tour.yaml#death --steps 80
plan: ${instance}
description: Guided tour; the robot learns which exhibit to show next and when to say more.

parameters: [exhibits]          # each instance gives its list of exhibit numbers
instances: tour.data.yaml       # death, tools, religion, art

actions:
  doNothing: []
  describeTour: []
  gotoExhibit: [exhibit]
  describeExhibit: []
  describeMoreExhibit: []
  endTour: []
conditions: [visitorAsked]
outcomes:
  goal: [ended]
  fail: [stopped, abandoned]
state:
  visited: true                 # gotoExhibit_k_done places: the v_k features

define:
  nextExhibit:                  # "go to an exhibit not visited yet", one option per exhibit
    - for_each: exhibits
      as: k
      option: gotoExhibit_${k}
      once: true
      do:
        - action: gotoExhibit
          params: {exhibit: "${k}"}
        - goto: describe

steps:
  - label: idle
  - choice: start               # Table I row 0: doNothing -> doNothing, describeTour
    default: describeTour
    options:
      - option: describeTour
        once: true
      - option: doNothing
        do: [doNothing, {goto: idle}]
  - choice: firstExhibit        # row 1: describeTour -> gotoExhibit_*
    options:
      - use: nextExhibit
  - label: describe             # rows 2-7: gotoExhibit_k -> describeExhibit
  - describeExhibit
  - choice: afterExhibit        # row 8: -> unvisited exhibits, describeMoreExhibit, endTour
    default:
      if: visitorAsked
      then: describeMoreExhibit
    options:
      - use: nextExhibit
      - option: endTour
        do: [endTour, {goal: ended}]
      - option: describeMoreExhibit
        do:
          - describeMoreExhibit
          - choice: afterMore   # row 9: -> unvisited exhibits, endTour
            options:
              - use: nextExhibit
              - option: endTour
                do: [endTour, {goal: ended}]
