"""swarmcap: markerless multi-camera 3D human motion capture with global-local PSO.

Stable entry points: :func:`load_rig`, :class:`Rig`, :class:`Camera`.

Importing the package changes no process state (environment, numba's thread count); the one
process-wide setting swarmcap recommends is explicit: :func:`tune_openmp`, which the
``swarmcap`` command line and the timing benchmarks call before any parallel work.
"""

from __future__ import annotations

import os

from swarmcap.camera import Camera, Rig

__version__ = "0.1.0"

GOMP_SPINCOUNT = "30000"
"""Spin rounds of libgomp's threads after a parallel region (see :func:`tune_openmp`)."""


def tune_openmp() -> bool:
    """Shorten the spinning of numba's OpenMP threads (GNU libgomp) after a parallel region.

    libgomp's threads spin for 300,000 rounds after a parallel region before they sleep.  The
    tracker calls the fitness kernel some 60-200 times a frame with Python work (PSO updates,
    image decoding, the cue threads) in between, and spinning threads take the cores that work
    needs; sleeping at once (``OMP_WAIT_POLICY=passive``) costs a wake-up per call instead
    (measured: 20-pose batches 60 → 102 µs per pose).  30,000 rounds cover back-to-back calls.

    Sets ``GOMP_SPINCOUNT`` in ``os.environ`` unless the user chose a policy
    (``OMP_WAIT_POLICY`` or ``GOMP_SPINCOUNT`` already set).  libgomp reads it once, when it
    is loaded (numba's first parallel call): call this before any parallel work; later calls
    change nothing that runs.  Results never depend on it.

    Returns
    -------
    bool
        True when this call set the variable.
    """
    if "OMP_WAIT_POLICY" in os.environ or "GOMP_SPINCOUNT" in os.environ:
        return False
    os.environ["GOMP_SPINCOUNT"] = GOMP_SPINCOUNT
    return True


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


__all__ = ["Camera", "Rig", "__version__", "load_rig", "tune_openmp"]
