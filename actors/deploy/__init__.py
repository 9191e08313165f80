"""Deployment: one config schema, one builder for the demo (one process) and deploy
(one OS process per part), the single-process runner, the process runner and faults."""
