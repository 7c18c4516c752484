"""swarmcap: markerless multi-camera 3D human motion capture with global-local PSO.

Stable entry points: :func:`load_rig`, :class:`Rig`, :class:`Camera`.
"""

import os

# numba's OpenMP threads sleep between parallel regions instead of spinning: the tracker
# calls the fitness kernel some 60-200 times a frame with Python work (PSO updates, image
# decoding, the cue threads) in between, and spinning threads take the cores that work
# needs (measured: 10-20 % less CPU per frame, 10 % faster frames on 2 cores).  Set before
# numba starts its threads; an explicit OMP_WAIT_POLICY in the environment wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from swarmcap.camera import Camera, Rig  # noqa: E402

__version__ = "0.1.0"


def load_rig(path):  # type: ignore[no-untyped-def]
    """Read a calibration file of any supported format → :class:`Rig`.

    See :func:`swarmcap.io.calibration.load_rig` for the formats and options.
    """
    from swarmcap.io.calibration import load_rig as _load

    return _load(path)


__all__ = ["Camera", "Rig", "__version__", "load_rig"]
