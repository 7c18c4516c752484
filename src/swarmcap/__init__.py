"""swarmcap: markerless multi-camera 3D human motion capture with global-local PSO.

Stable entry points: :func:`load_rig`, :class:`Rig`, :class:`Camera`.
"""

import os

# numba's OpenMP threads (GNU libgomp) spin for a short while after a parallel region, then
# sleep: the tracker calls the fitness kernel some 60-200 times a frame with Python work (PSO
# updates, image decoding, the cue threads) in between, and threads spinning for libgomp's
# default 300,000 rounds take the cores that work needs; sleeping at once (a passive policy)
# costs a wake-up per call instead (measured: 20-pose batches 60 → 102 µs per pose).  30,000
# rounds cover back-to-back calls.  Set before numba starts its threads; OMP_WAIT_POLICY or
# GOMP_SPINCOUNT in the environment win.
if "OMP_WAIT_POLICY" not in os.environ:
    os.environ.setdefault("GOMP_SPINCOUNT", "30000")

from swarmcap.camera import Camera, Rig  # noqa: E402

__version__ = "0.1.0"


def load_rig(path: str | os.PathLike[str]) -> Rig:
    """Read a calibration file of any supported format → :class:`Rig`.

    Parameters
    ----------
    path : str or path-like
        Calibration file or folder (Calib.toml, Qualisys ``.qca.txt``, EasyMocap YAML,
        Bouguet/PARSEC ``.cal`` ...; picked from the path).

    Returns
    -------
    Rig
        OpenCV cameras, translations in metres, world as in the file.

    See :func:`swarmcap.io.calibration.load_rig` for the formats and its options.
    """
    from swarmcap.io.calibration import load_rig as _load

    return _load(path)


__all__ = ["Camera", "Rig", "__version__", "load_rig"]
