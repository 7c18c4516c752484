"""swarmcap.optim."""
