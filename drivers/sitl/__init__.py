"""Simulated ArduPilot-like MAVLink vehicles (copter and rover) for `ltlswarm sitl`."""
