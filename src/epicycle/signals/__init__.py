"""epicycle.signals."""
