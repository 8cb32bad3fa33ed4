"""Tests of pnpy.engagement."""
