"""swarmcap.io."""
