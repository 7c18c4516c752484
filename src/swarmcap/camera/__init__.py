"""Cameras, rigs and projection (OpenCV conventions; see :mod:`swarmcap.camera.model`)."""

from swarmcap.camera.model import (
    CalibrationError,
    Camera,
    Rig,
    distort_and_project,
    is_rotation,
    look_at,
    matrix_to_rodrigues,
    rodrigues_to_matrix,
)

__all__ = [
    "CalibrationError",
    "Camera",
    "Rig",
    "distort_and_project",
    "is_rotation",
    "look_at",
    "matrix_to_rodrigues",
    "rodrigues_to_matrix",
]
