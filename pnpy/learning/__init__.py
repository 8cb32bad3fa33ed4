"""Learning layer: policies that pick among a plan's options from experience."""

from pnpy.learning.ucbvi import UCBVI

__all__ = ["UCBVI"]
