"""Accuracy: GLPSO vs PSO at the paper's six budgets, several seeds, two synthetic captures.

Captures (4 cameras of the paper-like rig, 960×540, shadows and sensor noise on):

- ``gait``: 100 frames of procedural walking at 24 fps, 1.1 m/s along a half circle (a U-turn);
- ``qualisys``: 100 frames at 60 fps of the real marker recording
  ``mocap_c3d/ezc3d_Qualisys_fullbody_walk.c3d`` solved by IK (skipped without ../shared/data).

For every capture, method (PSO, GLPSO), budget (100/200/300 particles × 10/20 iterations) and
seed: the paper's d̄ (eq. 2) and σ̄ (eq. 3) over the 39 markers against the truth markers on the
rendered body, leg swaps, frames with d̄ > 150 mm, and the right knee / right tibia rows of
Table 2. Writes ``results[capture][method-budget] = {per_seed: [...], mean_error_mm: {mean, sd},
sigma_mm: {mean, sd}, ...}``, and the same for ``holdout[holdout_S]``: 48-frame straight walks
of the subjects of seeds ``--holdout-seeds`` (other clothes, skin, room and gait), GLPSO and PSO
300×20, one seed — a check that defaults chosen on the two captures carry over.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_accuracy.py [--quick] --out FILE.json``
(``--jobs 2`` runs two tracks at once with one numba thread each).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import QUALISYS, machine, make_capture, write_json  # noqa: E402

BUDGETS = [(100, 10), (200, 10), (300, 10), (100, 20), (200, 20), (300, 20)]
METHODS = ["pso", "glpso"]


def _one(job: tuple[str, str, str, int, int, int, str, int]) -> dict[str, Any]:
    cap_dir, name, method, n, it, seed, work, threads = job
    import numba

    from swarmcap.evaluate.run_eval import evaluate_run
    from swarmcap.io.capture import open_capture
    from swarmcap.track import TrackerConfig, track

    numba.set_num_threads(threads)
    cap = open_capture(cap_dir)
    cfg = TrackerConfig(method=method, particles=n, iterations=it, seed=seed, overlay_every=0,
                        checkpoint_every=1000, threads=threads)
    out = Path(work) / "runs" / f"{name}-{method}-{n}x{it}-s{seed}"
    t0 = time.perf_counter()
    res = track(cap, cfg, out, progress=False)
    dt = time.perf_counter() - t0
    ev = evaluate_run(out, plots=False)
    pm = ev["per_marker"]
    return {"capture": name, "label": f"{method}-{n}x{it}", "seed": seed,
            "mean_error_mm": ev["mean_error_mm"], "sigma_mm": ev["sigma_mm"],
            "rms_mm": ev["rms_mm"], "leg_swaps": ev.get("leg_swaps", {}).get("swaps"),
            "frames_over_150mm": ev["frames_over_150mm"],
            "max_frame_mean_mm": ev["max_frame_mean_mm"],
            "RKNE": pm.get("RKNE"), "RTIB": pm.get("RTIB"),
            "groups": {g: v["mean_error_mm"] for g, v in ev["groups"].items()},
            "s_per_frame": res.timing["s_per_frame"], "wall_s": dt}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="30 frames, 2 seeds, 3 budgets")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--seeds", type=int, default=None)
    ap.add_argument("--frames", type=int, default=None)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--work", type=Path, default=None)
    ap.add_argument("--captures", nargs="*", default=["gait", "qualisys"])
    ap.add_argument("--budgets", nargs="*", default=None, help="e.g. 300x20 100x10")
    ap.add_argument("--holdout-seeds", type=int, nargs="*", default=[7, 8, 9],
                    help="extra 48-frame walks of other subjects, GLPSO and PSO 300×20, seed 0")
    ap.add_argument("--resume", action="store_true",
                    help="keep the runs already in --out (same frames) and run only the rest")
    args = ap.parse_args()
    from swarmcap.evaluate.metrics import aggregate

    frames = args.frames or (30 if args.quick else 100)
    seeds = args.seeds or (2 if args.quick else 5)
    budgets = BUDGETS if not args.quick else [(100, 10), (300, 10), (300, 20)]
    if args.budgets:
        budgets = [tuple(int(v) for v in b.split("x")) for b in args.budgets]  # type: ignore[misc]
    work = args.work or Path(tempfile.mkdtemp(prefix="bench_acc_"))
    caps: dict[str, Path] = {}
    if "gait" in args.captures:
        caps["gait"] = make_capture(work / "gait", "gait-turn", frames, (960, 540), 101)
    if "qualisys" in args.captures:
        if QUALISYS.exists():
            caps["qualisys"] = make_capture(work / "qualisys", str(QUALISYS), frames,
                                            (960, 540), 202, fps=60.0)
        else:
            print(f"skipping the qualisys capture: {QUALISYS} not found", flush=True)
    # seed-major order: every finished seed is a complete comparison of all settings
    jobs_threads = 1 if args.jobs > 1 else 2
    jobs = [(str(p), name, m, n, it, s, str(work), jobs_threads)
            for s in range(seeds) for name, p in caps.items() for (n, it) in budgets
            for m in METHODS]
    # hold-out subjects (clothes, skin, room and gait from other seeds; straight walk): a check
    # that the defaults, chosen on the two captures above, carry over; reported apart
    for hs in args.holdout_seeds:
        hp = make_capture(work / f"holdout_{hs}", "gait", 48, (960, 540), hs)
        jobs += [(str(hp), f"holdout_{hs}", m, 300, 20, 0, str(work), jobs_threads)
                 for m in METHODS]
    rows: list[dict[str, Any]] = []
    elapsed_before = 0.0
    if args.resume and args.out.exists():
        import json

        old = json.loads(args.out.read_text())
        if old.get("frames") != frames:
            raise SystemExit(f"{args.out}: made with {old.get('frames')} frames, not {frames}")
        rows = [r for sec in ("results", "holdout") for cap_res in old.get(sec, {}).values()
                for v in cap_res.values() for r in v["per_seed"]]
        elapsed_before = float(old.get("elapsed_s", 0.0))
        done = {(r["capture"], r["label"], r["seed"]) for r in rows}
        jobs = [j for j in jobs if (j[1], f"{j[2]}-{j[3]}x{j[4]}", j[5]) not in done]
        print(f"resuming: {len(rows)} runs kept from {args.out}, {len(jobs)} to go", flush=True)
    t0 = time.perf_counter()
    doc: dict[str, Any] = {"machine": machine(), "frames": frames, "seeds": seeds,
                           "size": "960x540", "work": str(work)}

    def summarise() -> None:
        results: dict[str, Any] = {}
        holdout: dict[str, Any] = {}
        for r in rows:
            sec = holdout if r["capture"].startswith("holdout_") else results
            sec.setdefault(r["capture"], {}).setdefault(r["label"], {"per_seed": []})[
                "per_seed"].append(r)
        for cap_res in [*results.values(), *holdout.values()]:
            for v in cap_res.values():
                ps = v["per_seed"]
                for key in ("mean_error_mm", "sigma_mm", "rms_mm", "frames_over_150mm",
                            "max_frame_mean_mm", "s_per_frame"):
                    v[key] = aggregate([p[key] for p in ps])
                v["leg_swaps"] = aggregate([p["leg_swaps"] for p in ps
                                            if p["leg_swaps"] is not None])
                for mk in ("RKNE", "RTIB"):
                    v[mk] = {k: aggregate([p[mk][k] for p in ps if p[mk] and p[mk][k]])
                             for k in ("mean_error_mm", "sigma_mm")}
        doc["results"] = results
        doc["holdout"] = holdout
        doc["glpso_beats_pso"] = {
            c: {f"{n}x{it}": (r[f"glpso-{n}x{it}"]["mean_error_mm"]["mean"]
                              < r[f"pso-{n}x{it}"]["mean_error_mm"]["mean"])
                for (n, it) in budgets if f"glpso-{n}x{it}" in r and f"pso-{n}x{it}" in r}
            for c, r in results.items()}
        doc["elapsed_s"] = elapsed_before + time.perf_counter() - t0
        write_json(args.out, doc)

    if args.jobs > 1:
        import multiprocessing as mp

        # spawn, not fork: the parent has started numba's OpenMP threads while rendering
        with ProcessPoolExecutor(args.jobs, mp_context=mp.get_context("spawn")) as pool:
            for r in pool.map(_one, jobs):
                rows.append(r)
                print(f"{r['capture']} {r['label']} seed {r['seed']}: d̄ {r['mean_error_mm']:.1f}"
                      f" σ̄ {r['sigma_mm']:.1f} mm, swaps {r['leg_swaps']}, "
                      f"{r['s_per_frame']:.2f} s/frame", flush=True)
                summarise()
    else:
        for j in jobs:
            rows.append(_one(j))
            summarise()
    summarise()
    print(f"wrote {args.out} in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    import swarmcap

    swarmcap.tune_openmp()  # libgomp's spin policy, before numba starts its threads
    main()
