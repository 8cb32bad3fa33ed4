"""Running a plan on a robot or a simulation: `runner` (the run loop on a clock), `actions`
(action classes, their lifecycle and bindings files), `knowledge` (the conditions guards read)
and `monitors` (observers of a run: console, JSON lines, engagement, the episode recorder)."""
