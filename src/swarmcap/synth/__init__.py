"""swarmcap.synth: synthetic captures with exact ground truth.

Submodules (imported on use, they pull in numba kernels): ``motion_record`` (the
:class:`Motion` record), ``motion`` (procedural gait, resampling, choosing a source),
``motion_files`` (BVH, C3D and TRC motions, marker files through :mod:`swarmcap.ik`),
``rigs`` (paper / ring / file rigs), ``surface``, ``render`` and ``background`` (the
renderer) and ``capture_writer`` (capture folders).
"""

__all__ = [
    "background", "capture_writer", "motion", "motion_files", "motion_record", "render", "rigs",
    "surface",
]
