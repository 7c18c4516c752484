"""swarmcap.io: everything that reads or writes files; the only place units are converted.

Submodules (imported on use; some pull in OpenCV or numba):

- ``calibration``, ``calib_formats``: camera rigs from/to TOML, OpenCV YAML, Qualisys,
  HumanEva, PARSEC and other calibration files (:func:`swarmcap.load_rig`);
- ``capture``, ``layouts``, ``scaled``: capture folders, foreign folder layouts (Pose2Sim,
  FreeMoCap, anipose), working copies at another image size;
- ``frames``, ``images``: frame ranges, video and image sequences;
- ``markers``, ``bvh``, ``openpose``: C3D/TRC markers, BVH motions, OpenPose keypoints;
- ``poses``, ``exports``, ``runfiles``, ``outdir``: run outputs and output folders;
- ``parsec``, ``parsec_capture``: the PARSEC bodytrack data set;
- ``text``: reading a field file with one message rule; ``protocols``: what the pipeline
  reads from a capture (``CaptureLike``).
"""

__all__ = [
    "bvh", "calib_formats", "calibration", "capture", "exports", "frames", "images", "layouts",
    "markers", "openpose", "outdir", "parsec", "parsec_capture", "poses", "protocols",
    "runfiles", "scaled", "text",
]
