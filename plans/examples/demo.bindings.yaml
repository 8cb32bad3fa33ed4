# Simulated actions for every example plan (actions/demo.py), so each runs with
#   pnpy run plans/examples/PLAN.yaml --actions plans/examples/demo.bindings.yaml --virtual-clock
# Conditions are closed-world here: an atom no one sets is false, not unknown.
timeout: 120
actions_dir: ../../actions
conditions:
  closed_world: true
  fluents:
    personHere: true      # greeter: somebody is there ...
    saidYes: true         # ... and wants the tour
actions:
  say_*: demo.say
  wait_*: demo.wait
  gotoPose_*: demo.gotoPose
  gotoExhibit_*: demo.gotoExhibit
  gotoDock: demo.gotoPose
  dock: {impl: demo.goto, params: {target: dock, distance: 1.0}}
  describe*: {impl: demo.say, params: {text: "this exhibit is a bronze age urn found near the river"}}
  endTour: {impl: demo.say, params: {text: thank you and goodbye}}
  doNothing: {impl: demo.wait, params: {seconds: 2}}
  askTour: {impl: demo.say, params: {text: would you like a tour}}
  checkBattery: {impl: demo.wait, params: {seconds: 1}}
  pickLeaflet: {impl: demo.wait, params: {seconds: 3}}
  handOver: {impl: demo.say, params: {text: here is your leaflet}}
  lights_*: demo.lights
