# The museum actions of Table I, simulated: each takes its nominal time (walking distance at
# the robot's speed, speech length at the voice's rate, from exhibits.data.yaml) on the run's
# clock, and the simulated visitor reacts to it. Used by `pnpy study` (pnpy/museum/sim.py),
# which gives the actions the tour's simulated world. On the robot: robot.bindings.yaml.
timeout: 900
actions:
  doNothing: pnpy.museum.actions:DoNothing
  describeTour: pnpy.museum.actions:DescribeTour
  gotoExhibit_*: pnpy.museum.actions:GotoExhibit
  describeExhibit: pnpy.museum.actions:DescribeExhibit
  describeMoreExhibit: pnpy.museum.actions:DescribeMoreExhibit
  endTour: pnpy.museum.actions:EndTour
