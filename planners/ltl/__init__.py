"""planners/ltl package."""
