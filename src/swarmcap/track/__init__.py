"""The frame loop (paper §2.3): cues → PSO / GLPSO / APF → poses, checkpoints and run files."""

from swarmcap.track.config import METHODS, TrackerConfig
from swarmcap.track.loop import TrackResult, track

__all__ = ["METHODS", "TrackResult", "TrackerConfig", "track"]
