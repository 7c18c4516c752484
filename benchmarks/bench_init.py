"""Automatic initial pose: success rate over synthetic captures with random heading/position.

Each trial renders an 8-frame 4-camera capture (paper rig, 960×540 or --size) of a walking
subject with a random heading and start position and random appearance, drops its
``initial_pose.toml`` (so the skin model is the generic one, as for a user's footage), runs
:func:`swarmcap.track.init.initial_pose_from_capture` on frame 0 (the direction of travel
from frame 6) and compares with the truth.  ``--standing`` more trials freeze the walk at
frame 0 (no direction of travel: the fallback that refines each heading and its opposite).  A trial
succeeds when the mean error of the 39 virtual markers is below ``--threshold`` mm (default
80) — i.e. a pose the tracker can start from.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_init.py [--quick] --out FILE.json``
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, write_json  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--trials", type=int, default=None)
    ap.add_argument("--standing", type=int, default=None,
                    help="extra trials of a person standing still (default 8, --quick 2)")
    ap.add_argument("--threshold", type=float, default=80.0)
    ap.add_argument("--size", default="960x540")
    args = ap.parse_args()
    from swarmcap.body import virtual_markers
    from swarmcap.cues import CueConfig, CueExtractor
    from swarmcap.fitness import FitnessConfig, FitnessEngine
    from swarmcap.io.capture import open_capture
    from swarmcap.synth.capture_writer import write_capture
    from swarmcap.synth.motion import procedural_gait
    from swarmcap.synth.render import RenderSettings
    from swarmcap.synth.rigs import paper_rig, parse_size
    from swarmcap.track.init import initial_pose_from_capture

    trials = args.trials or (3 if args.quick else 24)
    standing = args.standing if args.standing is not None else (2 if args.quick else 8)
    work = Path(tempfile.mkdtemp(prefix="bench_init_"))
    rig = paper_rig(parse_size(args.size))
    rows = []
    for k in range(trials + standing):
        still = k >= trials  # frozen mid-stride: no direction of travel, the fallback
        rng = np.random.default_rng(1000 + k)
        heading = float(rng.uniform(-np.pi, np.pi))
        start = tuple(rng.uniform(-0.8, 0.8, 2))
        mot = procedural_gait(8, 24.0, heading=heading, start=start, rng=rng)
        if still:
            mot = dataclasses.replace(mot, poses=np.repeat(mot.poses[:1], len(mot.poses), 0))
        cap_dir = work / f"trial{k}"
        write_capture(cap_dir, mot, rig, seed=1000 + k, settings=RenderSettings())
        (cap_dir / "initial_pose.toml").unlink()  # as a user's footage: no pose given
        cap = open_capture(cap_dir)
        truth = cap.truth_poses()
        assert truth is not None
        ext = CueExtractor.from_capture(cap, CueConfig())  # generic skin model (no pose)
        eng = FitnessEngine(cap.rig, cap.shape, FitnessConfig())
        t0 = time.perf_counter()
        pose, info = initial_pose_from_capture(cap, ext, eng, eng.evaluate, 0, cap.n_frames,
                                               np.random.default_rng(k))
        dt = time.perf_counter() - t0
        err = 1e3 * float(np.linalg.norm(virtual_markers(pose[None], cap.shape)
                                         - virtual_markers(truth[:1], cap.shape), axis=-1).mean())
        dyaw = float(np.rad2deg(np.angle(np.exp(1j * (pose[3] - truth[0, 3])))))
        walk = info["walk_direction"]
        rows.append({"trial": k, "standing": still, "heading_deg": float(np.rad2deg(heading)),
                     "mean_marker_error_mm": err, "yaw_error_deg": dyaw, "seconds": dt,
                     "walk_direction_deg": None if walk is None else float(np.rad2deg(walk)),
                     "success": err < args.threshold})
        print(rows[-1], flush=True)
    walks = [r for r in rows if not r["standing"]]
    still_rows = [r for r in rows if r["standing"]]
    write_json(args.out, {"machine": machine(), "size": args.size, "threshold_mm": args.threshold,
                          "trials": rows,
                          "success_rate": float(np.mean([r["success"] for r in walks])),
                          "success_rate_standing": float(np.mean([r["success"]
                                                                  for r in still_rows]))
                          if still_rows else None,
                          "median_seconds": float(np.median([r["seconds"] for r in rows]))})

if __name__ == "__main__":
    import swarmcap

    swarmcap.tune_openmp()  # libgomp's spin policy, before numba starts its threads
    main()
