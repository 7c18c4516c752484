"""swarmcap.track."""
