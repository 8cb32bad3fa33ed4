# The raw form mixed with steps: a hand-drawn interrupt on a structured action.
#   pnpy dry-run plans/examples/describe_with_stop.yaml --steps 20 --condition visitorLeft=2-2
plan: describe_with_stop
description: Describe an exhibit, unless the visitor walks away.
conditions: [visitorLeft]
outcomes:
  goal: [ended]
  fail: [abandoned]

steps:
  - describeExhibit
  - endTour

raw:
  places:
    - {id: gone, label: abandoned fail}
  transitions:
    - {id: t_left, label: "[visitorLeft] describeExhibit.interrupt"}
  arcs:
    - [describeExhibit.exec, t_left]   # a structured place, by its label text
    - [t_left, gone]
