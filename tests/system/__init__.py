"""Tests of the running system's pure parts: world, store, clock, operator flow, report."""
