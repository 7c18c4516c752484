"""Motions from files: BVH (retargeted), C3D and TRC markers (inverse kinematics).

:func:`load_motion_file` returns a :class:`swarmcap.synth.motion.Motion` at the file's own
frame rate (``swarmcap.synth.motion.motion_from_file`` resamples it).  Invalid IK frames
(too few markers) are NaN rows in ``poses``/``extra``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from swarmcap.errors import InputError


def load_motion_file(path: str | os.PathLike[str], *, static: str | os.PathLike[str] | None = None,
                     height: float | None = None, units: str = "auto",
                     up_axis: str | None = None, **ik_kw: Any) -> Any:
    """Load a motion from a ``.bvh``, ``.c3d`` or ``.trc`` file.

    Parameters
    ----------
    path : path-like
    static : path-like, optional
        Static trial (.c3d/.trc) for the marker-based calibration.
    height : float, optional
        Subject stature [m] (default: estimated).
    units : str
        BVH length unit (``"auto"``, ``"in"``, ``"cm"``, ``"mm"``, ``"m"``).
    up_axis : {"x", "y", "z"}, optional
        C3D lab up axis (default: from the file, else Z).
    **ik_kw
        Passed to :func:`swarmcap.synth.ik.fit_markers`.

    Returns
    -------
    Motion
        ``poses (T, 26)``, ``extra (T, 6)`` (ankle/wrist flexion from the data, spine/neck bend
        0), ``fps`` of the file, ``shape`` = the cuboid body with the fitted lengths,
        ``markers`` = the recorded markers (c3d/trc) or None (bvh), ``source`` = the path.

    Raises
    ------
    InputError
        Unknown extension, unknown marker set or BVH skeleton.
    """
    from swarmcap.synth.motion import Motion  # owned by the synth engineer

    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".bvh":
        from swarmcap.io.bvh import retarget_bvh

        res = retarget_bvh(p, units=units, height=height, **ik_kw)
        return Motion(poses=res.poses, extra=res.extra, fps=res.markers.fps, shape=res.shape,
                      markers=None, source=str(p))
    if ext in (".c3d", ".trc"):
        from swarmcap.io.markers import read_markers
        from swarmcap.synth.ik import fit_markers

        kw: dict[str, Any] = {"up_axis": up_axis} if ext == ".c3d" else {}
        data = read_markers(p, **kw)
        st = read_markers(static) if static is not None else None
        res = fit_markers(data, static=st, height=height, **ik_kw)
        return Motion(poses=res.poses, extra=res.extra, fps=data.fps, shape=res.shape,
                      markers=data, source=str(p))
    raise InputError(f"{p}: unknown motion file type {ext!r} (expected .bvh, .c3d or .trc)")
