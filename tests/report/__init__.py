"""Tests of pnpy.report."""
