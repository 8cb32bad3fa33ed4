"""Tests of pnpy.ros."""
