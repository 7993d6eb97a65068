"""epicycle.analysis."""
