"""Tracking speed: seconds per frame of GLPSO/PSO on 4 views at 960×540, with and without cues.

``s_per_frame[label]`` is the whole frame (cue extraction from the images + optimisation);
``s_per_frame_no_cues[label]`` the optimisation alone (fitness evaluations and optimiser
bookkeeping), with the cues of each frame computed beforehand.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_track.py [--quick] --out FILE.json``
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, make_capture, write_json  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--work", type=Path, default=None, help="Folder for the capture.")
    args = ap.parse_args()
    import numba

    from swarmcap.cues import CueConfig, CueExtractor
    from swarmcap.fitness import FitnessConfig, FitnessEngine
    from swarmcap.io.capture import open_capture
    from swarmcap.optim import SigmaConfig, glpso_frame, paper_budgets, predict_pelvis, pso_frame

    work = args.work or Path(tempfile.mkdtemp(prefix="bench_track_"))
    frames = 6 if args.quick else 16
    cap = open_capture(make_capture(work / "gait", "gait", frames, (960, 540), 11))
    truth = cap.truth_poses()
    assert truth is not None
    ext = CueExtractor.from_capture(cap, CueConfig())
    sigma = SigmaConfig().vector(cap.info.fps)
    configs = [("glpso", 300, 20), ("glpso", 100, 10), ("pso", 300, 20), ("pso", 100, 10)]
    res: dict[str, object] = {"machine": machine(), "frames": frames, "size": "960x540",
                              "threads": numba.get_num_threads()}
    with_cues: dict[str, float] = {}
    no_cues: dict[str, float] = {}
    cue_ms: list[float] = []
    engine = FitnessEngine(cap.rig, cap.shape, FitnessConfig())
    for method, n, it in configs:
        label = f"{method}-{n}x{it}"
        rng = np.random.default_rng(0)
        per, per_opt = [], []
        prev, prev2 = truth[0].copy(), None
        for t in range(1, frames):
            t0 = time.perf_counter()
            cues = ext(t, ext.read_images(cap, t), predict_pelvis(prev, prev2))
            engine.set_frame(cues)
            t1 = time.perf_counter()
            if method == "glpso":
                est, _ = glpso_frame(engine.evaluate, prev, prev2, paper_budgets(n), it, sigma,
                                     rng)
            else:
                est, _ = pso_frame(engine.evaluate, prev, prev2, n, it, sigma, rng)
            t2 = time.perf_counter()
            if t > 1:  # frame 1 includes numba's first calls
                per.append(t2 - t0)
                per_opt.append(t2 - t1)
                cue_ms.append(1e3 * (t1 - t0))
            prev2, prev = prev, est
        with_cues[label] = float(np.median(per))
        no_cues[label] = float(np.median(per_opt))
        print(f"{label}: {with_cues[label]:.3f} s/frame with cues, {no_cues[label]:.3f} without",
              flush=True)
    res["s_per_frame"] = with_cues
    res["s_per_frame_no_cues"] = no_cues
    res["cues_ms_per_frame"] = float(np.median(cue_ms))
    res["paper_s_per_frame_4_cores"] = {"glpso-300x20": 6.0, "glpso-100x10": 1.1}
    write_json(args.out, res)


if __name__ == "__main__":
    main()
