"""Tests of pnpy.core."""
