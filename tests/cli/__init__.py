"""Tests of the `pnpy` command line as a whole: bad input, the example plans, run policies."""
