"""Tests of pnpy.learning."""
