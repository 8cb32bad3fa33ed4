"""The simulated museum study: exhibit map, visitor models and the study around them."""
