"""The frame loop (paper §2.3): cues → PSO / GLPSO / APF → poses, checkpoints and run files.

- :func:`track` (:mod:`~swarmcap.track.loop`): the entry point; one pass
  (:mod:`~swarmcap.track.tracking_pass`) or passes on rebuilt plates
  (:mod:`~swarmcap.track.passes`);
- :class:`RunConfig` (:mod:`~swarmcap.track.config`): every setting of a run, one tree, as
  ``run.toml`` records it;
- :class:`~swarmcap.track.state.RunState`: frames done, the generator, the checkpoint;
- :class:`~swarmcap.track.outputs.RunWriter`: the run folder's files.
"""

from swarmcap.track.config import METHODS, RunConfig, TrackerConfig
from swarmcap.track.loop import track
from swarmcap.track.tracking_pass import TrackResult

__all__ = ["METHODS", "RunConfig", "TrackResult", "TrackerConfig", "track"]
