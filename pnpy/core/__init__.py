"""The core: plans (labels, guards, the net they label), the executor and its events, the
executable interface, the static choice policy, built-in time conditions, clocks and located
diagnostics. It imports only `pnpy.petri` and the standard library (and NumPy through it)."""
