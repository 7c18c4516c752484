"""CLI command groups; each module defines typer commands registered by :mod:`swarmcap.cli`.

``calib`` (show/convert calibrations), ``cues`` (cue images of a capture), ``ik`` (inverse
kinematics of a marker trial), ``synth`` (synthetic captures) and ``track``.
"""

__all__ = ["calib", "cues", "ik", "synth", "track"]
