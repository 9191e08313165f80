"""planners/subtasks package."""
