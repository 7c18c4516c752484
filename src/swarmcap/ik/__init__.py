"""swarmcap.ik: inverse kinematics of the body to marker trajectories (``swarmcap ik``).

Modules: ``markersets`` (labels → landmarks of the IK body), ``model`` (the IK body, its
forward kinematics, :class:`IKModel`), ``solve`` (one frame: Jacobian, bounded least squares,
cold starts), ``calibration`` (lengths and marker offsets) and ``fit`` (:func:`fit_markers`,
the whole trial, and its outputs).  Used by the ``ik`` command, by ``swarmcap synth --motion``
for marker files and by the BVH retargeting of :mod:`swarmcap.io.bvh`.
"""

from swarmcap.ik.fit import IKResult, fit_markers, write_ik_outputs
from swarmcap.ik.markersets import IK_SEG, IK_SEGMENTS, MarkerMap, map_label
from swarmcap.ik.model import IK_DOF_NAMES, LENGTH_NAMES, N_Q, IKModel, model_from_layout
from swarmcap.ik.solve import initial_pose, solve_frame

__all__ = [
    "IK_DOF_NAMES", "IK_SEG", "IK_SEGMENTS", "LENGTH_NAMES", "N_Q", "IKModel", "IKResult",
    "MarkerMap", "fit_markers", "initial_pose", "map_label", "model_from_layout", "solve_frame",
    "write_ik_outputs",
]
