# The tour-guide robot of the paper (Del Duchetto & Hanheide, "Learning on the job"): one tour
# definition, instantiated for the four tours of the museum. The exhibits of each tour, their
# positions and texts are in exhibits.data.yaml (also read by the simulated actions and visitors).
#
# Every action of Table I is a learnable action; the choice points leave open exactly the
# successors Table I lists (pnpy learn space plans/museum/tour.yaml prints that table):
#   doNothing -> doNothing, describeTour (once)       describeTour -> gotoExhibit_*
#   gotoExhibit_k -> describeExhibit                  describeExhibit -> unvisited exhibits, describeMoreExhibit, endTour
#   describeMoreExhibit -> unvisited exhibits, endTour    endTour -> doNothing
# The static policy is the museum's fixed tour: the exhibits in order, and describe more only
# when the visitor asks. A visitor who presses stop ends the tour as `stopped`; one who walks
# away, as `abandoned`.
plan: ${instance}
description: ${title}, a guided tour by the museum robot

parameters: [title, intro_words, exhibits]
instances: exhibits.data.yaml#tours     # death (6 exhibits), tools, religion, art (5 each)

actions:
  doNothing: []
  describeTour: []
  gotoExhibit: [exhibit]
  describeExhibit: []
  describeMoreExhibit: []
  endTour: []
conditions: [visitorAsked, stopPressed, visitorLeft]
outcomes:
  goal: [ended]
  fail: [stopped, abandoned]

learning:
  # A: Table I's action ids 0..10, the same for every tour.
  actions: [doNothing, describeTour, gotoExhibit_1, gotoExhibit_2, gotoExhibit_3, gotoExhibit_4,
            gotoExhibit_5, gotoExhibit_6, describeExhibit, describeMoreExhibit, endTour]
  features: [gotoExhibit_*]        # v_1..v_6: which exhibits were visited. `visitorAsked` (what
                                   # the static rule reads) could be a state bit too, but it makes
                                   # four copies of every decision after an exhibit and measured
                                   # worse (docs/museum.md, "What the simulation gives")
  initial: doNothing               # the robot idles until a visitor comes
  level: false                     # the engagement level is the reward, not part of the state:
                                   # 1,250 tours cannot fill three copies of every state
                                   # (docs/museum.md, "What the simulation gives")
  choices: [firstExhibit, afterExhibit, afterMore]   # what the robot learns: the order and when
                                   # to say more; a tour starts at the visitor's request (`start`
                                   # keeps its default), the robot never idles in front of them
  reward: [describeExhibit]        # the museum's reward: the engagement while an exhibit is shown
                                   # (docs/museum.md, "The museum's reward"); other steps pay 0

define:
  nextExhibit:                     # "an exhibit not shown yet": one option per exhibit
    - for_each: exhibits
      as: e
      option: gotoExhibit_${e.id}
      once: true
      do:
        - action: gotoExhibit
          params: {exhibit: "${e.id}"}
        - goto: describe

steps:
  - label: idle
  - choice: start
    default: describeTour
    options:
      - option: describeTour
        once: true
      - option: doNothing
        do: [doNothing, {goto: idle}]
  - choice: firstExhibit
    options:
      - use: nextExhibit
  - label: describe
  - describeExhibit
  - choice: afterExhibit
    default:
      if: visitorAsked
      then: describeMoreExhibit    # else the next exhibit in the tour's order, then endTour
    options:
      - use: nextExhibit
      - option: endTour
        do: [{goto: bye}]
      - option: describeMoreExhibit
        do:
          - describeMoreExhibit
          - choice: afterMore
            options:
              - use: nextExhibit
              - option: endTour
                do: [{goto: bye}]
  - label: bye
  - endTour
  - parallel:                      # the tour has ended, and the robot idles again
      - [{goal: ended}]
      - [{goto: idle}]

rules:
  - if: stopPressed
    during: '*'
    do: [{fail_plan: stopped}]
  - if: visitorLeft
    during: '*'
    do: [{fail_plan: abandoned}]
