"""planners/allocation package."""
