"""swarmcap.evaluate: how good a run is (paper §3).

Submodules (imported on use): ``metrics`` (per-marker mean error and its deviation, eq. 2
and 3), ``run_eval`` (a run against the truth of its capture or recorded markers),
``reference`` (against a 3D keypoint reference or 2D OpenPose keypoints) and
``parsec_compare`` (against PARSEC bodytrack's own output).
"""

__all__ = ["metrics", "parsec_compare", "reference", "run_eval"]
