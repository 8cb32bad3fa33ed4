# Waits for a visitor, offers a tour and reads the answer; gives up politely.
#   pnpy dry-run plans/examples/greeter.yaml --steps 40 --condition personHere=1-99 --condition saidYes=8-99
plan: greeter
description: Wait for a visitor, offer a tour, take them to the start of the tour.

actions:
  checkBattery: []
  dock: []
  say: [phrase]
  askTour: []
  gotoPose: [x, y]
conditions: [batteryLow, personHere, saidYes, saidNo]
outcomes:
  goal: [accepted]
  fail: [declined, nobody, lost]

steps:
  - sense: checkBattery             # a sensing action: its outcome picks the branch
    if: batteryLow
    then: [dock, {fail: nobody}]
  - label: waiting
  - wait: personHere                # wait up to 120 s for someone to come close
    timeout: 120
    on_timeout: [{fail: nobody}]
  - action: say
    params: {phrase: hello}
  - askTour
  - wait: saidYes or saidNo
    timeout: 20
    on_timeout: [{goto: waiting}]   # no answer: start over
  - if: saidYes
    then:
      - action: say
        params: {phrase: great}
    else:
      - action: say
        params: {phrase: goodbye}
      - fail: declined
  - action: gotoPose                # runs gotoPose_3_1 with {x: 3, y: 1, timeout: 60}
    params: {x: 3, y: 1}
    timeout: 60
    on_timeout:
      - action: say
        params: {phrase: lost}
      - fail: lost
  # falling off the end reaches the first declared goal: `accepted goal`
