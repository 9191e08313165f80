"""The edge actor: the shell of `planners.edge.core` for one robot group."""
