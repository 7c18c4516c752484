"""Forward-kinematics speed: numba kernel vs NumPy reference for a swarm of poses.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_fk.py [--quick] --out FILE.json``
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from swarmcap.body import (
    LOWER,
    UPPER,
    forward_kinematics,
    forward_kinematics_reference,
    shape_from_height,
)


def _median_time(fn, repeats: int) -> float:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    import numba

    shape = shape_from_height(1.75)
    q = np.random.default_rng(0).uniform(LOWER, UPPER, (300, 26))
    forward_kinematics(q, shape)  # compile / load cache
    reps = 20 if args.quick else 200
    res: dict[str, object] = {
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "cpus": __import__("os").cpu_count(), "numba": numba.__version__},
        "poses": 300,
    }
    for threads in (1, 2):
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        res[f"numba_ms_{threads}thread"] = 1e3 * _median_time(
            lambda: forward_kinematics(q, shape), reps)
    res["reference_ms"] = 1e3 * _median_time(
        lambda: forward_kinematics_reference(q, shape), 3 if args.quick else 10)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=2))
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    import swarmcap

    swarmcap.tune_openmp()  # libgomp's spin policy, before numba starts its threads
    main()
