"""swarmcap.cues."""
