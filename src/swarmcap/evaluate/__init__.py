"""swarmcap.evaluate."""
