"""epicycle.cli."""
