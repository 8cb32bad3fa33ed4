"""Tools over a loaded plan: `analysis` (reachability, conflicts, traps), `render` (Graphviz
drawings) and `dryrun` (a run with scripted actions and conditions)."""
