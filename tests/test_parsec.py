"""PARSEC bodytrack reader: files, 31-DOF cone-body kinematics, silhouettes, edge map."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from swarmcap.errors import InputError
from swarmcap.io.parsec import (
    N_DOF,
    ParsecBody,
    cone_points,
    euler_zxy,
    open_parsec,
    parsec_edge_map,
    parsec_fk,
    read_body,
    read_poses,
)

SEQ = Path(__file__).resolve().parents[2] / "shared" / "data" / "parsec-bodytrack" / "sequenceB_2"
needs_data = pytest.mark.skipif(not SEQ.exists(), reason=f"PARSEC data not found at {SEQ}")


def toy_body() -> ParsecBody:
    L = np.zeros(18)
    L[[0, 1, 2, 3, 5, 6, 7, 9, 10, 11, 13, 14, 15, 17]] = [
        0.58, 0.1, 0.42, 0.45, 0.11, 0.39, 0.46, 0.24, 0.21, 0.22, 0.18, 0.24, 0.25, 0.27]
    radii = np.array([[0.16, 0.16], [0.09, 0.08], [0.08, 0.08], [0.09, 0.08], [0.08, 0.08],
                      [0.06, 0.04], [0.04, 0.03], [0.06, 0.04], [0.04, 0.03], [0.1, 0.1]])
    return ParsecBody(radii=radii, scale=np.ones((10, 2)), lengths=L)


def test_euler_order_zxy():
    a, b, c = 0.3, -0.2, 1.1
    Rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    Ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    Rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    assert np.allclose(euler_zxy(a, b, c), Rz @ Rx @ Ry)


def test_fk_zero_pose_geometry():
    body = toy_body()
    q = np.zeros(N_DOF)
    q[3:6] = [100.0, -200.0, 900.0]                      # mm
    T = parsec_fk(q, body)
    assert T.shape == (10, 4, 4)
    assert np.allclose(T[0, :3, 3], [0.1, -0.2, 0.9])    # pelvis, m
    assert np.allclose(T[0, :3, 2], [0, 0, 1])           # torso axis up
    for k in (1, 3):                                     # thighs hang down along local +z
        assert np.allclose(T[k, :3, 2], [0, 0, -1])
    # shin starts one thigh length below the hip
    assert np.isclose(np.linalg.norm(T[2, :3, 3] - T[1, :3, 3]), body.lengths[2])
    assert np.isclose(T[9, 2, 3], 0.9 + body.lengths[0])  # head at the neck
    for R in T[:, :3, :3]:
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)
    # batch = loop, cone points lie on the rims
    assert np.allclose(parsec_fk(np.stack([q, q]), body)[1], T)
    pts = cone_points(q, body, n=8)
    assert pts.shape == (10, 16, 3)
    assert np.allclose(np.linalg.norm(pts[0, :8, :2] - [0.1, -0.2], axis=1), 0.16)


def test_readers_reject_bad_files(tmp_path):
    p = tmp_path / "pose.txt"
    p.write_text("1 2 3\r\n")
    with pytest.raises(InputError, match="multiple of 31"):
        read_poses(p)
    with pytest.raises(InputError, match="58"):
        read_body(p)
    with pytest.raises(InputError, match="cannot read"):
        read_poses(tmp_path / "missing.txt")
    with pytest.raises(InputError, match="CALIB"):
        open_parsec(tmp_path)


def test_edge_map_step():
    g = np.zeros((20, 30), np.uint8)
    g[:, 15:] = 200
    e = parsec_edge_map(g)
    assert e.shape == g.shape and e.dtype == np.uint8
    assert e[10, 14] > 50 and e[10, 3] == 0 and e[0].max() == 0


@needs_data
def test_sequence_and_initial_pose_matches_fg():
    seq = open_parsec(SEQ)
    assert (seq.n_cameras, seq.n_frames) == (4, 2)
    assert seq.initial_pose.shape == (31,)
    assert np.isclose(seq.initial_pose[5], 867.287)
    assert seq.reference_poses("poses_frames2_particles2000_layers5.txt").shape == (2, 31)
    from swarmcap.io.parsec import part_masks

    for c in range(4):
        fg = seq.fg(c, 0)
        img = seq.image(c, 0)
        assert img.shape == fg.shape == (480, 640)
        pm = part_masks(seq.rig[c], seq.initial_pose, seq.body)
        # FORMAT.md: 98-100 % of the projected initial torso lies in the FG maps
        assert fg[pm[0]].mean() > 0.95, c
        assert fg[pm.any(axis=0)].mean() > 0.85, c
