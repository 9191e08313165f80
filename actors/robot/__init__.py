"""The robot actor and how it executes subtasks (through its driver)."""
