# Execution rules woven into a YAML plan (see docs/execution-rules.md for the rule syntax).
#   pnpy dry-run plans/examples/fetch_leaflet.yaml --steps 30 --condition lowBattery=2-2
plan: fetch_leaflet
description: Fetch a leaflet for a visitor; dock if the battery runs low on the way.
outcomes:
  goal: [delivered]
  fail: [stopped]

steps:
  - action: gotoPose
    params: {x: 5, y: 0}
  - pickLeaflet
  - action: gotoPose
    params: {x: 0, y: 2}
  - handOver

rules:
  - if: lowBattery
    during: gotoPose*
    do: [dock, {fail_plan: stopped}]
