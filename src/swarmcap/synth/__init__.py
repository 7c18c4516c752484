"""swarmcap.synth: synthetic captures with exact ground truth.

Modules (imported lazily, they pull in numba kernels): ``motion`` (Motion, procedural gait,
resampling, motion files), ``rigs`` (paper / ring / file rigs), ``surface``, ``render`` and
``background`` (the renderer), ``capture_writer`` (capture folders), ``motion_files`` and
``ik`` (BVH and marker-driven motions).
"""
