"""Optional (runs where the ``pose2sim`` package and OpenSim are installed): Pose2Sim's own marker
augmentation and OpenSim kinematics run on a run's ``joints.trc`` and give ankle angles.

``pip install pose2sim`` brings OpenSim (the ``opensim`` wheel) and its LSTM marker augmenter;
the test lays out a Pose2Sim project (``pose-3d/<trial>.trc``, ``Config.toml``) from a tracked
synthetic walk and calls ``markerAugmentation.augment_markers_all`` and
``kinematics.kinematics_all`` as Pose2Sim's pipeline does.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("Pose2Sim", reason="the pose2sim package is not installed (optional)")
pytest.importorskip("opensim", reason="OpenSim is not installed (optional)")


def _read_mot(path: Path) -> tuple[list[str], np.ndarray]:
    lines = path.read_text().splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.strip().lower() == "endheader")
    cols = lines[i + 1].split("\t")
    data = np.array([[float(v) for v in ln.split("\t")] for ln in lines[i + 2:] if ln.strip()])
    return [c.strip() for c in cols], data


def test_pose2sim_augmenter_and_kinematics_on_joints_trc(tmp_path: Path) -> None:
    import tomllib

    from Pose2Sim import kinematics, markerAugmentation

    from swarmcap.cli import main
    from swarmcap.synth.capture_writer import write_capture
    from swarmcap.synth.motion import build_motion
    from swarmcap.synth.render import RenderSettings
    from swarmcap.synth.rigs import paper_rig

    cap = tmp_path / "cap"
    write_capture(cap, build_motion("gait", 30, 30.0, seed=4), paper_rig((320, 180)), seed=4,
                  settings=RenderSettings())
    run = tmp_path / "run"
    assert main(["track", str(cap), "--particles", "60", "--iterations", "6", "--no-progress",
                 "--overlay-every", "0", "--out", str(run)]) == 0
    proj = tmp_path / "project"
    (proj / "pose-3d").mkdir(parents=True)
    shutil.copy(run / "joints.trc", proj / "pose-3d" / "walk.trc")
    (proj / "Config.toml").write_text(
        "[project]\nproject_dir = '" + str(proj) + "'\nparticipant_height = 1.75\n"
        "participant_mass = 70.0\nframe_range = 'all'\nmulti_person = false\n"
        "[pose]\npose_model = 'BODY_25B'\n"
        "[markerAugmentation]\nfeet_on_floor = false\nmake_c3d = false\n"
        "[kinematics]\nuse_augmentation = true\nuse_simple_model = false\n"
        "right_left_symmetry = true\ndefault_height = 1.75\nremove_individual_scaling_setup = "
        "true\nremove_individual_ik_setup = true\nfilter_ik = false\n"
        "large_hip_knee_angles = 45\ntrimmed_extrema_percent = 50\n"
        "parallel_workers_kinematics = 1\n")
    config = tomllib.loads((proj / "Config.toml").read_text())
    markerAugmentation.augment_markers_all(config)
    lstm = list((proj / "pose-3d").glob("*_LSTM*.trc"))
    assert lstm, "the augmenter wrote no _LSTM file"
    kinematics.kinematics_all(config)
    mots = list((proj / "kinematics").glob("*.mot"))
    assert mots, "OpenSim IK wrote no .mot"
    cols, data = _read_mot(mots[0])
    for c in ("ankle_angle_r", "ankle_angle_l", "knee_angle_r", "hip_flexion_r"):
        assert c in cols, cols
    ankle = data[:, cols.index("ankle_angle_r")]
    assert np.all(np.isfinite(ankle)) and np.ptp(ankle) > 1.0  # not stuck at exactly 0
