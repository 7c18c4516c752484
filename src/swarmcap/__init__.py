"""swarmcap: markerless multi-camera 3D human motion capture with global-local PSO.

Stable entry points: :func:`load_rig`, :class:`Rig`, :class:`Camera`.
"""

from swarmcap.camera import Camera, Rig

__version__ = "0.1.0"


def load_rig(path):  # type: ignore[no-untyped-def]
    """Read a calibration file of any supported format → :class:`Rig`.

    See :func:`swarmcap.io.calibration.load_rig` for the formats and options.
    """
    from swarmcap.io.calibration import load_rig as _load

    return _load(path)


__all__ = ["Camera", "Rig", "__version__", "load_rig"]
