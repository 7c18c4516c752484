"""CLI command groups; each module defines typer commands registered by :mod:`swarmcap.cli`.

``calib`` (show/convert calibrations), ``cues`` (cue images of a capture), ``experiment``
(the paper's grid; ``batch``), ``ik`` (inverse kinematics of a marker trial), ``synth``
(synthetic captures) and ``track``.
"""

__all__ = ["calib", "cues", "experiment", "ik", "synth", "track"]
