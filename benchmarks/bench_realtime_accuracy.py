"""Accuracy of ``swarmcap track --realtime`` on the accuracy benchmark's two captures.

The ``--realtime`` preset (:func:`swarmcap.track.config.realtime_config`: GLPSO 100×10, the
960×540 captures tracked at 480×270) with coarse fractions 0.5 (the preset's), 0 and 0.7,
``--seeds`` seeds each, scored as ``bench_accuracy.py`` scores (d̄, eq. 2, over the 39 markers).

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_realtime_accuracy.py --work WORK --out
FILE.json`` where ``WORK`` holds ``bench_accuracy.py``'s captures (``WORK/gait``,
``WORK/qualisys``; made here when missing).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import QUALISYS, machine, make_capture, write_json  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--coarse", type=float, nargs="*", default=[0.5, 0.0, 0.7])
    args = ap.parse_args()
    from swarmcap.evaluate.run_eval import evaluate_run
    from swarmcap.io.capture import open_capture
    from swarmcap.track import RunConfig, track
    from swarmcap.track.config import realtime_config

    caps = {"gait": make_capture(args.work / "gait", "gait-turn", 100, (960, 540), 101)}
    if QUALISYS.exists():
        caps["qualisys"] = make_capture(args.work / "qualisys", str(QUALISYS), 100, (960, 540),
                                        202, fps=60.0)
    doc: dict[str, Any] = {"machine": machine(), "seeds": args.seeds, "results": {}}
    for name, path in caps.items():
        cap = open_capture(path)
        for f in args.coarse:
            label = f"realtime-c{round(100 * f)}"
            errs, spf = [], []
            for seed in range(args.seeds):
                run = realtime_config(RunConfig(), [c.size for c in cap.rig])
                run = run.with_coarse_fraction(f).with_options(seed=seed)
                out = args.work / "realtime" / name / label / f"seed{seed}"
                r = track(cap, run, out, progress=False, force=True)
                ev = evaluate_run(out, plots=False)
                errs.append(float(ev["mean_error_mm"]))
                spf.append(float(r.timing["s_per_frame"]))
                print(f"{name} {label} seed {seed}: d̄ {errs[-1]:.1f} mm, "
                      f"{spf[-1]:.3f} s/frame", flush=True)
            doc["results"].setdefault(name, {})[label] = {
                "per_seed_mm": errs, "mean_mm": float(np.mean(errs)),
                "sd_mm": float(np.std(errs, ddof=1)) if len(errs) > 1 else 0.0,
                "median_mm": float(np.median(errs)), "s_per_frame": spf}
            write_json(args.out, doc)


if __name__ == "__main__":
    import swarmcap

    swarmcap.tune_openmp()
    main()
