"""Tests of pnpy.exec_rules."""
