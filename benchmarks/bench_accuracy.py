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

The grid runs through :mod:`swarmcap.evaluate.experiment` (the code of ``swarmcap experiment
paper``), whose tables land in ``WORK/experiment/tables``; a rerun with the same ``--work``
computes only the runs not finished.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_accuracy.py [--quick] --out FILE.json``
(``--jobs 2`` runs two tracks at once with one numba thread each, on a Dask LocalCluster).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import QUALISYS, machine, make_capture, write_json  # noqa: E402

BUDGETS = [(100, 10), (200, 10), (300, 10), (100, 20), (200, 20), (300, 20)]
METHODS = ["pso", "glpso"]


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
    ap.add_argument("--methods", nargs="*", default=METHODS)
    ap.add_argument("--coarse-fraction", type=float, default=0.0,
                    help="share of every stage's first iterations at half resolution")
    ap.add_argument("--resume", action="store_true",
                    help="(kept for old scripts) finished runs in --work are always reused")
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
    # the grid is swarmcap.evaluate.experiment's (seed-major: every finished seed is a complete
    # comparison); its runs live in WORK/experiment and a rerun with the same --work resumes
    from swarmcap.evaluate.experiment import grid, run_experiment

    jobs_threads = 1 if args.jobs > 1 else 2
    exp = work / "experiment"
    specs = grid(list(caps.values()), exp, seeds=seeds, particles=[], iterations=[],
                 methods=args.methods, budgets=budgets, threads=[jobs_threads],
                 coarse_fraction=args.coarse_fraction)
    # hold-out subjects (clothes, skin, room and gait from other seeds; straight walk): a check
    # that the defaults, chosen on the two captures above, carry over; reported apart
    holdouts = [make_capture(work / f"holdout_{hs}", "gait", 48, (960, 540), hs)
                for hs in args.holdout_seeds]
    if holdouts:
        specs += grid(holdouts, exp, seeds=1, particles=[], iterations=[],
                      methods=args.methods, budgets=[(300, 20)], threads=[jobs_threads],
                      coarse_fraction=args.coarse_fraction)
    rows: list[dict[str, Any]] = []
    elapsed_before = 0.0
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

    def said(r: dict[str, Any]) -> None:
        print(f"{r['name']} {r['label']} seed {r['seed']}: d̄ {r['mean_error_mm']:.1f}"
              f" σ̄ {r['sigma_mm']:.1f} mm, swaps {r['leg_swaps']}, "
              f"{r['s_per_frame']:.2f} s/frame", flush=True)

    scheduler = f"dask-local:{args.jobs}" if args.jobs > 1 else "local"
    rows = [{**r, "capture": r["name"]}
            for r in run_experiment(specs, exp, scheduler, on_result=said)]
    summarise()
    print(f"wrote {args.out} in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    import swarmcap

    swarmcap.tune_openmp()  # libgomp's spin policy, before numba starts its threads
    main()
