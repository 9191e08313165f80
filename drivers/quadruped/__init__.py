"""Quadruped bridge: protocol codec, simulated robot server, and the bridge driver."""
