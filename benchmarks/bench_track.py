"""Tracking speed: frames per second of ``swarmcap track`` on 4 views, cues and decoding included.

Runs :func:`swarmcap.track.track` itself (as ``swarmcap track`` does) on synthetic captures of
procedural walking, 4 cameras, at 480×270 and 960×540, from two kinds of footage:

- ``png``: the PNG images ``swarmcap synth`` writes (compression level 1, as most tools write);
- ``mp4``: the same frames as MP4 videos (``mp4v``), the common case for users' footage.

Settings (``--settings``; ``c50`` = ``GLPSOConfig.coarse_fraction`` 0.5, the first half of every
stage's iterations scored on the cues binned 2 × 2):

- ``480x270 glpso-100x10`` and ``glpso-100x10-c50`` (``--realtime``'s), the issue's 24 frames/s;
- ``960x540 glpso-300x20``, ``-c50`` and ``-c70``, the issue's 0.15 s a frame.

For every run: ``wall_s_per_frame``, the wall-clock time from the end of frame 2 to the end of
the last frame over those frames (everything the loop does, decoding of the next frame in the
background included: what a user waits), and the medians over frames of the fitness
(``fitness_ms``) and cue (``cues_ms``) time.  Every setting runs ``--repeats`` times,
interleaved with the others; the figures are medians over the repeats; ``fps`` is
1 / ``wall_s_per_frame``.  ``decode_ms_per_frame`` is the decoding of one 4-view frame alone.
``speed_probe_start``/``_end``: the fitness kernel's µs per pose at 960×540 before and after
(:func:`speed_probe`), to tell a slow phase of the shared machine from a slow program.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_track.py [--quick] --out FILE.json``
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, make_capture, write_json  # noqa: E402

SETTINGS = {
    "480x270": [("glpso", 100, 10, 0.0), ("glpso", 100, 10, 0.5)],
    "960x540": [("glpso", 300, 20, 0.0), ("glpso", 300, 20, 0.5), ("glpso", 300, 20, 0.7)],
}
TARGETS = {"480x270 glpso-100x10": {"fps_at_least": 24.0},
           "960x540 glpso-300x20": {"s_per_frame_at_most": 0.15}}


def to_mp4(capture: Path, out: Path) -> Path:
    """A copy of a synthetic capture whose images are MP4 videos (``videos/<cam>.mp4``)."""
    import shutil

    import cv2

    if (out / "capture.toml").exists():
        return out
    out.mkdir(parents=True, exist_ok=True)
    for item in capture.iterdir():
        if item.name != "images":
            (shutil.copytree if item.is_dir() else shutil.copy2)(item, out / item.name)
    import tomllib

    text = (capture / "capture.toml").read_text()
    fps = float(tomllib.loads(text)["capture"].get("fps", 24.0))
    (out / "capture.toml").write_text(text.replace('footage = "images"', 'footage = "videos"'))
    (out / "videos").mkdir(exist_ok=True)
    for cam in sorted((capture / "images").iterdir()):
        files = sorted(cam.glob("*.png"))
        first = cv2.imread(str(files[0]))
        h, w = first.shape[:2]
        vw = cv2.VideoWriter(str(out / "videos" / f"{cam.name}.mp4"),
                             cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
        for f in files:
            vw.write(cv2.imread(str(f)))
        vw.release()
    return out


def speed_probe(capture: Path) -> dict[str, float]:
    """The fitness kernel's µs per 4-view pose on frame 3 of ``capture`` (300 poses around the
    truth, 1 and 2 threads, median of 7): how fast the machine is at the time (these shared
    machines vary by 1.5-2× over a day; ``bench/fitness.json`` has the same measure)."""
    import numba

    from swarmcap.cues import CueExtractor
    from swarmcap.fitness import FitnessEngine
    from swarmcap.io.capture import open_capture

    cap = open_capture(capture)
    truth = cap.truth_poses()
    assert truth is not None
    cues = CueExtractor.from_capture(cap)(3, cap.frames(3), truth[3])
    poses = truth[3] + 0.03 * np.random.default_rng(0).standard_normal((300, 26))
    out = {}
    for th in (1, 2):
        eng = FitnessEngine(cap.rig, cap.shape, threads=min(th, numba.get_num_threads()))
        eng.set_frame(cues)
        eng.evaluate(poses)
        ts = []
        for _ in range(7):
            t0 = time.perf_counter()
            eng.evaluate(poses)
            ts.append(time.perf_counter() - t0)
        out[f"us_per_eval_{th}_threads"] = 1e6 * float(np.median(ts)) / len(poses)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="12 frames, 1 repeat")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--work", type=Path, default=None, help="Folder for the captures.")
    ap.add_argument("--repeats", type=int, default=3,
                    help="Runs of every setting, interleaved (medians over them).")
    ap.add_argument("--footage", nargs="*", default=["png", "mp4"])
    ap.add_argument("--sizes", nargs="*", default=list(SETTINGS))
    ap.add_argument("--coarse", type=float, nargs="*", default=None,
                    help="Only the settings with these coarse fractions (e.g. 0).")
    args = ap.parse_args()
    import numba

    from swarmcap.evaluate.experiment import coarse_tag
    from swarmcap.io.capture import open_capture
    from swarmcap.optim import GLPSOConfig
    from swarmcap.track import TrackerConfig, track

    work = args.work or Path(tempfile.mkdtemp(prefix="bench_track_"))
    frames = 12 if args.quick else 40
    repeats = 1 if args.quick else max(1, args.repeats)
    res: dict[str, Any] = {"machine": machine(), "frames": frames,
                           "threads": numba.get_num_threads(), "repeats": repeats,
                           "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"),
                           "gomp_spincount": os.environ.get("GOMP_SPINCOUNT"),
                           "targets": TARGETS}
    probe_cap = make_capture(work / "gait_960x540", "gait", frames, (960, 540), 11)
    res["speed_probe_start"] = speed_probe(probe_cap)
    print("speed probe:", res["speed_probe_start"], flush=True)
    for size in args.sizes:
        w, h = (int(v) for v in size.split("x"))
        png = make_capture(work / f"gait_{size}", "gait", frames, (w, h), 11)
        sources = {"png": png}
        if "mp4" in args.footage:
            sources["mp4"] = to_mp4(png, work / f"gait_{size}_mp4")
        for tag in args.footage:
            cap = open_capture(sources[tag])
            t0 = time.perf_counter()
            for i in range(frames):
                cap.frames(i)
            decode = 1e3 * (time.perf_counter() - t0) / frames
            runs: dict[str, list[dict[str, float]]] = {}
            for rep in range(repeats):
                for method, n, it, coarse in SETTINGS[size]:
                    if args.coarse is not None and coarse not in args.coarse:
                        continue
                    label = f"{method}-{n}x{it}{coarse_tag(coarse)}"
                    cap = open_capture(sources[tag])  # a fresh reader, as a user's run has
                    stamps: list[float] = []
                    cfg = TrackerConfig(method=method, particles=n, iterations=it, seed=0,
                                        overlay_every=0, checkpoint_every=1000)
                    if coarse:  # (a run of the code before coarse to fine leaves it out)
                        cfg = replace(cfg, glpso=GLPSOConfig(coarse_fraction=coarse))
                    r = track(cap, cfg, work / "runs" / f"{size}-{tag}-{label}-r{rep}",
                              progress=False, force=True,
                              on_frame=lambda t, p, s=stamps: s.append(time.perf_counter()))
                    rows = r.fitness_rows[3:]  # the first frames include numba's first calls
                    wall = (stamps[-1] - stamps[2]) / (len(stamps) - 3)
                    one = {"wall_s_per_frame": wall,
                           "fitness_ms": 1e3 * float(np.median([x["fitness_s"] for x in rows])),
                           "cues_ms": 1e3 * float(np.median([x["cues_s"] for x in rows])),
                           "evaluations": float(np.median([x["evaluations"] for x in rows])),
                           "coarse_evaluations": float(np.median(
                               [x.get("coarse_evaluations", 0.0) for x in rows]))}
                    runs.setdefault(label, []).append(one)
                    print(f"{size} {tag} {label} run {rep + 1}: {wall:.4f} s/frame "
                          f"({1 / wall:.1f} fps), fitness {one['fitness_ms']:.1f} ms, "
                          f"cues {one['cues_ms']:.1f} ms", flush=True)
            out: dict[str, Any] = {"decode_ms_per_frame": decode}
            for label, rr in runs.items():
                med = {k: float(np.median([x[k] for x in rr])) for k in rr[0]}
                med["fps"] = 1.0 / med["wall_s_per_frame"]
                med["runs"] = [x["wall_s_per_frame"] for x in rr]  # type: ignore[assignment]
                out[label] = med
            res.setdefault(size, {})[tag] = out
            write_json(args.out, res)
    res["speed_probe_end"] = speed_probe(probe_cap)
    print("speed probe:", res["speed_probe_end"], flush=True)
    res["paper_s_per_frame_4_cores"] = {"glpso-300x20": 6.0, "glpso-100x10": 1.1}
    write_json(args.out, res)


if __name__ == "__main__":
    import swarmcap

    swarmcap.tune_openmp()  # libgomp's spin policy, before numba starts its threads
    main()
