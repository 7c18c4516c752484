"""Automatic initial pose (no initial_pose.toml): visual hull, direction of travel, heading
search, refinement."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from swarmcap.body import virtual_markers


@pytest.mark.parametrize("heading_deg", [60.0, -120.0])
def test_initial_pose_found_from_the_images(tmp_path: Path, heading_deg: float) -> None:
    from swarmcap.cues import CueConfig, CueExtractor
    from swarmcap.fitness import FitnessConfig, FitnessEngine
    from swarmcap.io.capture import open_capture
    from swarmcap.synth.capture_writer import write_capture
    from swarmcap.synth.motion import procedural_gait
    from swarmcap.synth.render import RenderSettings
    from swarmcap.synth.rigs import paper_rig
    from swarmcap.track.init import initial_pose_from_capture, walking_direction

    rng = np.random.default_rng(5)
    mot = procedural_gait(8, 24.0, heading=np.deg2rad(heading_deg), start=(0.3, -0.2), rng=rng)
    write_capture(tmp_path / "cap", mot, paper_rig((480, 270)), seed=5,
                  settings=RenderSettings())
    (tmp_path / "cap" / "initial_pose.toml").unlink()
    cap = open_capture(tmp_path / "cap")
    assert cap.initial_pose is None
    truth = cap.truth_poses()
    assert truth is not None
    with pytest.warns(UserWarning, match="generic skin model"):
        ext = CueExtractor.from_capture(cap, CueConfig())
    eng = FitnessEngine(cap.rig, cap.shape, FitnessConfig())
    pose, info = initial_pose_from_capture(cap, ext, eng, eng.evaluate, 0, cap.n_frames,
                                           np.random.default_rng(0))
    err = 1e3 * np.linalg.norm(virtual_markers(pose[None], cap.shape)
                               - virtual_markers(truth[:1], cap.shape), axis=-1).mean()
    yaw = np.rad2deg(np.angle(np.exp(1j * (pose[3] - truth[0, 3]))))
    assert err < 80.0, (err, yaw)
    assert abs(yaw) < 30.0
    walk = info["walk_direction"]
    assert walk is not None
    assert abs(np.rad2deg(np.angle(np.exp(1j * (walk - np.deg2rad(heading_deg)))))) < 30.0
    assert info["fitness"] == pytest.approx(float(eng.evaluate(pose[None])[0]))
    assert len(info["heading_scores"]) == 12
    # the same frame twice: no travel, no direction
    cues0 = ext(0, ext.read_images(cap, 0))
    assert walking_direction(cap.rig, cues0, cues0, 0.25) is None
