"""The test suite, one package per layer of pnpy (tests/core for pnpy/core, ...); shared helpers
in tests/helpers, fixture files in tests/fixtures."""
