"""epicycle.studies."""
