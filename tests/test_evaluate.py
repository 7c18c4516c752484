"""Evaluation metrics (paper eq. 2, 3), leg swaps, run-file round trips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from swarmcap.body import JOINT_NAMES, N_DOF, zero_pose
from swarmcap.evaluate.metrics import aggregate, leg_swaps, marker_errors
from swarmcap.io.poses import read_poses_csv, write_poses_csv
from swarmcap.track.outputs import write_fitness_csv


def test_marker_errors_match_equations() -> None:
    rng = np.random.default_rng(0)
    ref = rng.normal(size=(7, 3, 3))
    off = rng.normal(size=(7, 3, 3)) * 0.01
    est = ref + off
    est[2, 1] = np.nan  # missing sample is left out
    e = marker_errors(est, ref, ["A", "B", "C"])
    d = 1e3 * np.linalg.norm(off, axis=-1)
    d[2, 1] = np.nan
    for i in range(3):
        di = d[:, i][np.isfinite(d[:, i])]
        assert e.mean_mm[i] == pytest.approx(di.mean())  # eq. (2)
        assert e.sigma_mm[i] == pytest.approx(np.sqrt(np.sum((di - di.mean()) ** 2)
                                                      / (di.size - 1)))  # eq. (3)
    assert e.mean_error_mm == pytest.approx(np.mean(e.mean_mm))
    assert e.sigma_bar_mm == pytest.approx(np.mean(e.sigma_mm))
    out = e.to_dict()
    assert set(out["per_marker"]) == {"A", "B", "C"}
    with pytest.raises(ValueError, match="T, M, 3"):
        marker_errors(est[:, :2], ref, ["A", "B"])


def test_leg_swaps_counts_runs() -> None:
    T = 12
    truth = np.zeros((T, len(JOINT_NAMES), 3))
    li, ri = JOINT_NAMES.index("LKnee"), JOINT_NAMES.index("RKnee")
    truth[:, li, 1] = 0.1
    truth[:, ri, 1] = -0.1
    est = truth.copy()
    est[3:7, li, 1], est[3:7, ri, 1] = -0.1, 0.1  # 4 swapped frames: one swap
    est[9:11, li, 1] = -0.1  # 2 frames only: not a swap
    res = leg_swaps(est, truth)
    assert res["swaps"] == 1 and res["frames"] == [3] and res["swapped_frames"] == 6


def test_aggregate() -> None:
    a = aggregate([1.0, 2.0, 3.0])
    assert a["mean"] == 2.0 and a["sd"] == pytest.approx(1.0) and a["n"] == 3
    assert aggregate([])["n"] == 0


def test_poses_csv_round_trip(tmp_path: Path) -> None:
    P = np.stack([zero_pose(0.9 + 0.01 * k) for k in range(3)])
    P[1, 5] = np.nan
    write_poses_csv(tmp_path / "p.csv", P, frames=[4, 5, 6])
    f, Q, _, _ = read_poses_csv(tmp_path / "p.csv")
    assert f.tolist() == [4, 5, 6] and Q.shape == (3, N_DOF)
    np.testing.assert_array_equal(np.isnan(Q), np.isnan(P))
    np.testing.assert_array_equal(Q[np.isfinite(Q)], P[np.isfinite(P)])
    write_fitness_csv(tmp_path / "f.csv", [{"frame": 0, "a": 1.5}, {"frame": 1, "b": 2.0}])
    lines = (tmp_path / "f.csv").read_text().splitlines()
    assert lines[0] == "frame,a,b" and lines[2] == "1,,2.0"


def test_poses_csv_bad_input(tmp_path: Path) -> None:
    from swarmcap.errors import InputError

    p = tmp_path / "bad.csv"
    p.write_text("frame,x\n0,1\n")
    with pytest.raises(InputError, match="missing columns"):
        read_poses_csv(p)
