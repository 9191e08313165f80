"""The world actor: the simulated plant (`ltlswarm.planners.world`) on the bus."""
