"""The core: plans (labels, guards, the net they label), the executor and its events, the
executable interface, the static choice policy, built-in time conditions, clocks and located
diagnostics, the located-YAML reader and the engagement levels. It imports only `pnpy.petri`, the
standard library, NumPy (through the net) and PyYAML (the reader)."""
