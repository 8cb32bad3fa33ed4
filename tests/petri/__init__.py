"""Tests of pnpy.petri."""
