"""Tests of pnpy.tools."""
