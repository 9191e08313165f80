"""The operator actor: the scripted (or absent) operator of unattended runs."""
