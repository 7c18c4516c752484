"""The 11-cuboid, 26-DOF body model: skeleton, shape, forward kinematics, virtual markers."""

from swarmcap.body.kinematics import (
    cuboid_corners,
    forward_kinematics,
    forward_kinematics_reference,
    joint_centers,
    transform_points,
)
from swarmcap.body.markers import (
    JOINT_NAMES,
    MARKER_NAMES,
    joint_positions,
    marker_layout,
    virtual_markers,
)
from swarmcap.body.shape import BodyShape, local_corners, shape_from_height
from swarmcap.body.skeleton import (
    DOF,
    DOF_NAMES,
    DOFS,
    GROUPS,
    LOWER,
    N_DOF,
    N_SEGMENTS,
    PELVIS_DOFS,
    PELVIS_ROTATION,
    PELVIS_TRANSLATION,
    PELVIS_XY,
    SEG,
    SEGMENTS,
    UPPER,
    check_poses,
    clip_to_bounds,
    within_bounds,
    zero_pose,
)

__all__ = [
    "DOF", "DOF_NAMES", "DOFS", "GROUPS", "JOINT_NAMES", "LOWER", "MARKER_NAMES", "N_DOF",
    "N_SEGMENTS", "PELVIS_DOFS", "PELVIS_ROTATION", "PELVIS_TRANSLATION", "PELVIS_XY", "SEG",
    "SEGMENTS", "UPPER", "BodyShape", "check_poses", "clip_to_bounds", "cuboid_corners",
    "forward_kinematics", "forward_kinematics_reference", "joint_centers", "joint_positions",
    "local_corners", "marker_layout", "shape_from_height", "transform_points", "virtual_markers",
    "within_bounds", "zero_pose",
]
