"""epicycle.diagnosis."""
