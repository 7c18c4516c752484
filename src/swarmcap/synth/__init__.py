"""swarmcap.synth."""
