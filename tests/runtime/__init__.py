"""Tests of pnpy.runtime."""
