"""Tests of pnpy.museum."""
