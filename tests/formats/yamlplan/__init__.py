"""Tests of pnpy.formats.yamlplan."""
