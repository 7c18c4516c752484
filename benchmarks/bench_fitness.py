"""Benchmark of the fitness engine (µs per pose evaluation over 4 views).

Usage::

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_fitness.py [--quick] --out FILE.json

Set-up: four cameras near the corners of a room at (±3, ±3, 2.5) m looking at (0, 0, 1) m
(f = 1000 px at 960 px width, k1 = −0.12, k2 = 0.05), at 960×540 and 480×270; cues rasterised
from the cuboid model of a 1.75 m subject in a mid-stride pose (dilated by 1 px, 1 % pixel
noise); the swarm is the true pose perturbed by up to 5 cm / 10° per DOF.

Output JSON::

    {"machine": {...},
     "us_per_eval": {"960x540": {"1": µs, "2": µs}, "480x270": {"1": µs, "2": µs}},
     "frame_s": {"300x20": s, "100x10": s},
     "us_per_eval_min": {...}}      # same as us_per_eval, minimum over repeats

``us_per_eval`` is the median over repeats of (time of one ``evaluate`` of 300 poses) / 300
with ``numba.set_num_threads(1|2)`` (repeats interleave the four combinations); ``frame_s``
is the time of 300 particles × 20 iterations and 100 × 10 evaluations of a swarm at 960×540
with all available threads (median over repeats).  Timings are wall-clock: on a shared
machine read them together with the load averages recorded in ``machine``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numba
import numpy as np

from swarmcap.body import DOF, LOWER, UPPER, shape_from_height, zero_pose
from swarmcap.fitness import FitnessConfig, FitnessEngine

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from synthetic_cues import demo_rig, model_cues  # noqa: E402  (a test fixture, in tests/)


def walking_pose(shape_height: float) -> np.ndarray:
    """A mid-stride pose (26,) at the rig's centre, facing +X."""
    q = zero_pose(shape_height)
    q[DOF["pelvis_yaw"]] = 0.4
    q[DOF["hip_l_flexion"]] = 0.35
    q[DOF["hip_r_flexion"]] = -0.25
    q[DOF["knee_l_flexion"]] = 0.15
    q[DOF["knee_r_flexion"]] = 0.45
    q[DOF["shoulder_l_flexion"]] = -0.3
    q[DOF["shoulder_r_flexion"]] = 0.3
    q[DOF["shoulder_l_abduction"]] = 0.12
    q[DOF["shoulder_r_abduction"]] = 0.12
    q[DOF["elbow_l_flexion"]] = 0.3
    q[DOF["elbow_r_flexion"]] = 0.5
    return q


def swarm(q0: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` poses: ``q0`` perturbed uniformly by up to 5 cm / 10° per DOF, clipped to bounds."""
    scale = np.where(np.arange(q0.size) < 3, 0.05, np.deg2rad(10.0))
    return np.clip(q0 + rng.uniform(-1.0, 1.0, (n, q0.size)) * scale, LOWER, UPPER)


def machine_info() -> dict[str, object]:
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "platform": platform.platform(), "python": sys.version.split()[0], "cpu": cpu,
        "cpu_count": os.cpu_count(), "numba": numba.__version__, "numpy": np.__version__,
        "numba_max_threads": int(getattr(numba.config, "NUMBA_NUM_THREADS", 1)),
        "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
        "loadavg_start": list(os.getloadavg()),
    }


def bench(quick: bool) -> dict[str, object]:
    rng = np.random.default_rng(12345)
    shape = shape_from_height(1.75)
    q0 = walking_pose(shape.standing_pelvis_height())
    repeats = 5 if quick else 15
    P = 300
    info = machine_info()
    max_threads = int(getattr(numba.config, "NUMBA_NUM_THREADS", 1))
    engines = {}
    for size in ((960, 540), (480, 270)):
        rig = demo_rig(size)
        eng = FitnessEngine(rig, shape, FitnessConfig())
        eng.set_frame(model_cues(q0, rig, shape, rng, jitter=1, flip=0.01))
        poses = swarm(q0, P, rng)
        eng.evaluate(poses)  # compile / load the cache
        engines[f"{size[0]}x{size[1]}"] = (eng, poses)
    combos = [(key, nt) for key in engines for nt in (1, 2) if nt <= max_threads]
    times: dict[tuple[str, int], list[float]] = {c: [] for c in combos}
    # repeats interleave all combinations, so that load from other processes spreads evenly
    for _ in range(repeats):
        for key, nt in combos:
            eng, poses = engines[key]
            numba.set_num_threads(nt)
            t = time.perf_counter()
            eng.evaluate(poses)
            times[(key, nt)].append(time.perf_counter() - t)
    numba.set_num_threads(max_threads)
    res: dict[str, dict[str, float]] = {key: {} for key in engines}
    res_min: dict[str, dict[str, float]] = {key: {} for key in engines}
    for (key, nt), ts in times.items():
        res[key][str(nt)] = float(np.median(ts) / P * 1e6)
        res_min[key][str(nt)] = float(np.min(ts) / P * 1e6)
    frame: dict[str, float] = {}
    eng, _ = engines["960x540"]
    for n, it in ((300, 20), (100, 10)):
        sw = [swarm(q0, n, rng) for _ in range(it)]
        ft = []
        for _ in range(max(3, repeats // 3)):
            t = time.perf_counter()
            for x in sw:
                eng.evaluate(x)
            ft.append(time.perf_counter() - t)
        frame[f"{n}x{it}"] = float(np.median(ft))
    info["loadavg_end"] = list(os.getloadavg())
    info["threads_for_frame_s"] = max_threads
    info["repeats"] = repeats
    return {"machine": info, "us_per_eval": res, "frame_s": frame, "us_per_eval_min": res_min}


def sweep_weights() -> dict[str, object]:
    """The weight grid behind FitnessConfig's defaults (see ``swarmcap.fitness.config``).

    For each cue source ("rendered": swarmcap.synth frame + swarmcap.cues; "model": cues
    rasterised from the cuboid model with noise), three poses, 300 perturbations per scale
    (0.25, 0.5, 1 × 5 cm / 10°): margin = (f(true) − p99) / (f(true) − median) at scales
    0.5 and 1, worst case over poses and scales.
    """
    import itertools

    from test_fitness_landscape import perturb, pose, rendered_cues  # type: ignore[import-not-found]

    shape = shape_from_height(1.75)
    q2 = pose(0).copy()
    q2[DOF["pelvis_yaw"]] = -1.2
    q2[DOF["shoulder_r_abduction"]] = 0.8
    q2[DOF["elbow_l_flexion"]] = 1.2
    q2[DOF["hip_r_flexion"]] = 0.5
    q2[DOF["knee_r_flexion"]] = 0.9
    poses = (pose(0), pose(1), q2)
    out: dict[str, object] = {}
    for source in ("rendered", "model"):
        rng = np.random.default_rng(5)
        cases = []
        for i, q in enumerate(poses):
            if source == "rendered":
                rig, cues = rendered_cues(q, 3 + i)
            else:
                rig = demo_rig((480, 270))
                cues = model_cues(q, rig, shape, rng, jitter=1, shift=2, flip=0.03)
            cases.append((rig, q, cues, {s: perturb(q, s, 300, rng) for s in (0.5, 1.0)}))
        rows = []
        for w2, w3, pw in itertools.product((0.0, 0.25, 0.5, 1.0), (0.0, 0.3, 0.6),
                                            (0.0, 0.3, 0.5)):
            cfg = FitnessConfig(w1=1.0, w2=w2, w3=w3, part_weight=pw)
            margins = []
            for rig, q, cues, P in cases:
                eng = FitnessEngine(rig, shape, cfg)
                eng.set_frame(cues)
                ft = eng.evaluate(q)[0]
                for X in P.values():
                    f = eng.evaluate(X)
                    margins.append((ft - np.percentile(f, 99)) / (ft - np.median(f)))
            rows.append({"w2": w2, "w3": w3, "part_weight": pw,
                         "min_margin": float(min(margins)), "mean_margin": float(np.mean(margins))})
        rows.sort(key=lambda r: -float(r["min_margin"]))  # type: ignore[arg-type]
        out[source] = rows
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--out", type=Path, required=True, help="JSON file to write")
    ap.add_argument("--sweep-weights", action="store_true",
                    help="instead of timing, run the weight grid behind the default weights")
    args = ap.parse_args(argv)
    result = sweep_weights() if args.sweep_weights else bench(args.quick)
    tmp = args.out.with_name(args.out.name + ".tmp")
    tmp.write_text(json.dumps(result, indent=2) + "\n")
    os.replace(tmp, args.out)
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    import swarmcap

    swarmcap.tune_openmp()  # libgomp's spin policy, before numba starts its threads
    raise SystemExit(main())
