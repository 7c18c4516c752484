"""swarmcap.report."""
