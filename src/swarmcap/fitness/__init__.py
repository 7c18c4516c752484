"""swarmcap.fitness."""
