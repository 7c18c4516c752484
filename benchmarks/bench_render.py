"""Speed of the synthetic-capture renderer: 4 views of 960×540, walking-like poses.

Usage::

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_render.py [--quick] --out FILE.json

Builds a paper-like rig itself (4 cameras near the corners of a 6 × 5 m room, 2.5 m high,
looking at the centre, 960×540, f = 1000 px, mild barrel distortion), renders N frames of a
walking-like pose sequence over a procedural room (shadows, noise 2, blur 0.6: the defaults)
and writes::

    {"machine": {...}, "fps_4x960x540": ..., "ms_per_frame": median, "ms_min": ...,
     "threads": {"1": {...}, "2": {...}}, "stages_ms": {...}, "n_frames": N, ...}

``fps_4x960x540`` and ``ms_per_frame`` are for the default numba thread count; the figures
per thread count are under ``threads``.  The acceptance target is ≥ 5 frames/s (≤ 200 ms).
``build_surface`` (once per frame) is included in the per-frame time.  The load average of the
machine is recorded, since other processes sharing the cores slow every figure down.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numba
import numpy as np

from swarmcap.body import DOF, shape_from_height, zero_pose
from swarmcap.camera import Rig, look_at
from swarmcap.synth.background import make_backgrounds
from swarmcap.synth.render import RenderCache, RenderSettings, render_frame
from swarmcap.synth.surface import N_EXTRA, build_surface, random_appearance


def paper_rig(size: tuple[int, int] = (960, 540), f: float = 1000.0) -> Rig:
    """4 cameras near the corners of a 6 × 5 m room at 2.5 m, looking at (0, 0, 1)."""
    s = size[0] / 960
    corners = [(2.8, 2.3), (-2.8, 2.3), (-2.8, -2.3), (2.8, -2.3)]
    return Rig(tuple(look_at(f"cam{i + 1:02d}", (x, y, 2.5), (0.0, 0.0, 1.0), size, f * s,
                             (-0.08, 0.02, 0.0, 0.0, 0.0))
                     for i, (x, y) in enumerate(corners)))


def walking_poses(n: int, height: float = 1.75) -> tuple[np.ndarray, np.ndarray]:
    """A simple walking-like sequence (n, 26) and extra angles (n, 7) across the room."""
    shape = shape_from_height(height)
    q = np.tile(zero_pose(shape.standing_pelvis_height()), (n, 1))
    ph = np.linspace(0, 4 * np.pi, n, endpoint=False)
    q[:, DOF["pelvis_tx"]] = np.linspace(-1.2, 1.2, n)
    q[:, DOF["pelvis_tz"]] -= 0.02 * (1 - np.cos(2 * ph))
    for side, sg in (("l", 1.0), ("r", -1.0)):
        q[:, DOF[f"hip_{side}_flexion"]] = 0.35 * sg * np.sin(ph)
        q[:, DOF[f"knee_{side}_flexion"]] = 0.5 * np.clip(sg * np.sin(ph - 1.2), 0, None) + 0.05
        q[:, DOF[f"shoulder_{side}_flexion"]] = -0.3 * sg * np.sin(ph)
        q[:, DOF[f"elbow_{side}_flexion"]] = 0.3
    extra = np.zeros((n, N_EXTRA))
    extra[:, 0] = 0.2 * np.sin(ph)
    extra[:, 1] = -0.2 * np.sin(ph)
    return q, extra


def _time_frames(rig: Rig, bgs: list[np.ndarray], q: np.ndarray, extra: np.ndarray,
                 settings: RenderSettings, cache: RenderCache) -> list[float]:
    shape = shape_from_height(1.75)
    app = random_appearance(np.random.default_rng(1))
    rng = np.random.default_rng(2)
    times = []
    for i in range(len(q)):
        t0 = time.perf_counter()
        surf = build_surface(shape, q[i], extra[i], app)
        render_frame(rig, surf, bgs, settings, rng, cache=cache)
        times.append(time.perf_counter() - t0)
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer frames")
    ap.add_argument("--out", type=Path, required=True, help="JSON file to write")
    args = ap.parse_args()
    n = 10 if args.quick else 40
    rig = paper_rig()
    cache = RenderCache()                 # rays and occluder layers, kept across frames
    bgs = make_backgrounds(rig, np.random.default_rng(0), None, cache)
    q, extra = walking_poses(n)
    settings = RenderSettings()
    _time_frames(rig, bgs, q[:2], extra[:2], settings, cache)        # compile / warm the caches
    default_threads = numba.get_num_threads()
    per_threads = {}
    for th in sorted({1, default_threads}):
        numba.set_num_threads(th)
        ts = _time_frames(rig, bgs, q, extra, settings, cache)
        per_threads[str(th)] = {"ms_per_frame": 1e3 * float(np.median(ts)),
                                "ms_min": 1e3 * float(np.min(ts)),
                                "fps_4x960x540": 1.0 / float(np.median(ts))}
    numba.set_num_threads(default_threads)
    stages = {}
    for name, st in (("full", settings),
                     ("no_noise", RenderSettings(noise_sigma=0.0)),
                     ("no_noise_no_blur", RenderSettings(noise_sigma=0.0, blur_sigma=0.0)),
                     ("body_only", RenderSettings(noise_sigma=0.0, blur_sigma=0.0,
                                                  shadows=False))):
        ts = _time_frames(rig, bgs, q[: max(5, n // 4)], extra[: max(5, n // 4)], st, cache)
        stages[name] = 1e3 * float(np.median(ts))
    main_fig = per_threads[str(default_threads)]
    result = {
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "python": platform.python_version(), "cpu_count": os.cpu_count(),
                    "numba": numba.__version__, "numba_threads": default_threads,
                    "threading_layer": numba.threading_layer(),
                    "load_average": list(os.getloadavg())},
        "fps_4x960x540": main_fig["fps_4x960x540"],
        "ms_per_frame": main_fig["ms_per_frame"],
        "ms_min": main_fig["ms_min"],
        "threads": per_threads,
        "stages_ms": stages,
        "n_frames": n,
        "settings": {"shadows": True, "noise_sigma": settings.noise_sigma,
                     "blur_sigma": settings.blur_sigma},
        "target_fps": 5.0,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(args.out.suffix + ".tmp")
    tmp.write_text(json.dumps(result, indent=2))
    os.replace(tmp, args.out)
    print(json.dumps({k: result[k] for k in ("fps_4x960x540", "ms_per_frame", "threads",
                                             "stages_ms")}, indent=2))


if __name__ == "__main__":
    import swarmcap

    swarmcap.tune_openmp()  # libgomp's spin policy, before numba starts its threads
    main()
