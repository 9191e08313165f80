"""planners/assignment package."""
