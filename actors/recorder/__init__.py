"""The recorder: the run report built from the traffic (actor, observer, report, plots)."""
