"""OpenPose 2D keypoint files (one JSON per frame, as OpenPose and Pose2Sim write them).

Each file holds ``{"people": [{"pose_keypoints_2d": [u0, v0, c0, u1, v1, c1, ...]}, ...]}``
in pixels of the video (top-left origin) with a confidence in [0, 1].  :data:`BODY25B` maps
the keypoint names Pose2Sim uses (its ``.trc`` marker names) to the BODY_25B indices.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from swarmcap.errors import InputError
from swarmcap.io.text import read_text

BODY25B: dict[str, int] = {
    "Nose": 0, "LShoulder": 5, "RShoulder": 6, "LElbow": 7, "RElbow": 8, "LWrist": 9,
    "RWrist": 10, "LHip": 11, "RHip": 12, "LKnee": 13, "RKnee": 14, "LAnkle": 15,
    "RAnkle": 16, "Neck": 17, "Head": 18, "LBigToe": 19, "LSmallToe": 20, "LHeel": 21,
    "RBigToe": 22, "RSmallToe": 23, "RHeel": 24}
"""BODY_25B keypoint index of each Pose2Sim keypoint name."""


def read_openpose_json(path: str | Path, n_keypoints: int = 25
                       ) -> list[NDArray[np.float64]]:
    """The people of one OpenPose JSON file, each ``(n_keypoints, 3)``: u, v [px], confidence.

    Raises
    ------
    InputError
        The file is missing, not JSON, or a person's keypoint list has the wrong length.
    """
    p = Path(path)
    text = read_text(p, "OpenPose JSON", encoding="utf-8-sig")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{p}: not JSON ({exc.msg}, line {exc.lineno})") from None
    except (ValueError, RecursionError) as exc:  # e.g. a 5000-digit integer, deep nesting
        raise InputError(f"{p}: not JSON OpenPose can write "
                         f"({' '.join(str(exc).split())[:120] or type(exc).__name__})") from None
    if not isinstance(doc, dict):
        raise InputError(f"{p}: expected a JSON object with a 'people' list, got "
                         f"{type(doc).__name__}")
    plist = doc.get("people", [])
    if not isinstance(plist, list):
        raise InputError(f"{p}: 'people' must be a list, got {type(plist).__name__}")
    people = []
    for k, person in enumerate(plist):
        kp = person.get("pose_keypoints_2d") if isinstance(person, dict) else None
        if kp is None or (isinstance(kp, list) and not kp):
            continue
        if not isinstance(kp, list) or not all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in kp):
            raise InputError(f"{p}: person {k}: pose_keypoints_2d must be a flat list of "
                             "numbers")
        try:
            a = np.asarray(kp, dtype=np.float64)
        except OverflowError:
            raise InputError(f"{p}: person {k}: pose_keypoints_2d holds a number too large "
                             "for a float") from None
        if a.size != 3 * n_keypoints:
            raise InputError(f"{p}: person {k} has {a.size} pose_keypoints_2d values, expected "
                             f"{3 * n_keypoints} ({n_keypoints} keypoints × u, v, confidence)")
        if not np.all(np.isfinite(a)):
            raise InputError(f"{p}: person {k}: pose_keypoints_2d holds NaN or infinite values")
        people.append(a.reshape(n_keypoints, 3))
    return people
