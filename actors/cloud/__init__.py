"""The cloud actor (the shell of `planners.cloud.core`) and its SQLite repository."""
