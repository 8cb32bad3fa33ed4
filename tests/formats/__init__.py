"""Tests of pnpy.formats."""
