"""Cameras, rigs and projection (OpenCV conventions; see :mod:`swarmcap.camera.model`)."""

from swarmcap.camera.model import (
    CalibrationError,
    Camera,
    Rig,
    is_rotation,
    look_at,
    matrix_to_rodrigues,
    rodrigues_to_matrix,
)
from swarmcap.camera.projection import distort_and_project, distorted_pixel

__all__ = [
    "CalibrationError",
    "Camera",
    "Rig",
    "distort_and_project",
    "distorted_pixel",
    "is_rotation",
    "look_at",
    "matrix_to_rodrigues",
    "rodrigues_to_matrix",
]
