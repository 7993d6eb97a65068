"""epicycle.model."""
