"""OpenPose JSON reader (swarmcap.io.openpose)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from swarmcap.errors import InputError
from swarmcap.io.openpose import BODY25B, read_openpose_json


def test_read_people_and_names(tmp_path):
    kp = np.arange(75, dtype=float)
    f = tmp_path / "a.json"
    f.write_text(json.dumps({"version": 1.3, "people": [{"pose_keypoints_2d": kp.tolist()},
                                                        {"pose_keypoints_2d": []}]}))
    people = read_openpose_json(f)
    assert len(people) == 1 and people[0].shape == (25, 3)
    assert people[0][BODY25B["Head"]].tolist() == [54.0, 55.0, 56.0]
    assert len(set(BODY25B.values())) == len(BODY25B)


@pytest.mark.parametrize("text, match", [("{", "not JSON"),
                                         ('{"people": [{"pose_keypoints_2d": [1, 2]}]}',
                                          "expected 75")])
def test_bad_files_name_the_problem(tmp_path, text, match):
    f = tmp_path / "b.json"
    f.write_text(text)
    with pytest.raises(InputError, match=match):
        read_openpose_json(f)
    with pytest.raises(InputError, match="cannot read"):
        read_openpose_json(tmp_path / "missing.json")
