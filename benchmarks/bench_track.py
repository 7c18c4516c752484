"""Tracking speed: seconds per frame of GLPSO/PSO on 4 views at 960×540, with and without cues.

Runs :func:`swarmcap.track.track` itself (as ``swarmcap track`` does) on a synthetic capture.
``s_per_frame[label]`` is the median whole frame over the frames of ``--repeats`` interleaved
runs (cue extraction + optimisation; the next frame's images are decoded in the background
meanwhile); ``s_per_frame_no_cues[label]`` the same frames less their cue extraction.  Two
copies of the same capture are timed: footage as ordinary PNG (``png1``: compression level 1,
about 12 ms to decode one 960×540 image here, 46 ms for the 4 views) and as uncompressed PNG
(``png0``: ``swarmcap synth --png-level 0``, 3.6 ms per image), so that the decoder's share is
visible; ``decode_ms_per_frame`` gives it.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_track.py [--quick] --out FILE.json``
"""

from __future__ import annotations

import argparse
import os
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
    ap.add_argument("--repeats", type=int, default=2,
                    help="Runs of every setting, interleaved (the medians pool their frames).")
    args = ap.parse_args()
    import numba

    from swarmcap.io.capture import open_capture
    from swarmcap.track import TrackerConfig, track

    work = args.work or Path(tempfile.mkdtemp(prefix="bench_track_"))
    frames = 8 if args.quick else 24
    configs = [("glpso", 300, 20), ("glpso", 100, 10), ("pso", 300, 20), ("pso", 100, 10)]
    res: dict[str, object] = {"machine": machine(), "frames": frames, "size": "960x540",
                              "threads": numba.get_num_threads(), "repeats": args.repeats,
                              "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"),
                              "gomp_spincount": os.environ.get("GOMP_SPINCOUNT")}
    for tag, level in (("png1", 1), ("png0", 0)):
        cap = open_capture(make_capture(work / f"gait_{tag}", "gait", frames, (960, 540), 11,
                                        png_level=level))
        t0 = time.perf_counter()
        for i in range(frames):
            cap.frames(i)
        decode = 1e3 * (time.perf_counter() - t0) / frames
        frame_s: dict[str, list[float]] = {}
        no_cues_s: dict[str, list[float]] = {}
        cue_s: list[float] = []
        for rep in range(max(1, args.repeats)):
            for method, n, it in configs:
                label = f"{method}-{n}x{it}"
                out = work / "runs" / f"{tag}-{label}-r{rep}"
                r = track(cap, TrackerConfig(method=method, particles=n, iterations=it,
                                             seed=0, overlay_every=0, checkpoint_every=1000),
                          out, progress=False)
                rows = r.fitness_rows[2:]  # the first frames include numba's first calls
                frame_s.setdefault(label, []).extend(row["frame_s"] for row in rows)
                no_cues_s.setdefault(label, []).extend(row["frame_s"] - row["cues_s"]
                                                       for row in rows)
                cue_s += [row["cues_s"] for row in rows]
                print(f"{tag} {label} run {rep + 1}: "
                      f"{np.median([row['frame_s'] for row in rows]):.3f} s/frame", flush=True)
        with_cues = {k: float(np.median(v)) for k, v in frame_s.items()}
        no_cues = {k: float(np.median(v)) for k, v in no_cues_s.items()}
        for k in with_cues:
            print(f"{tag} {k}: {with_cues[k]:.3f} s/frame with cues, {no_cues[k]:.3f} without")
        res[tag] = {"s_per_frame": with_cues, "s_per_frame_no_cues": no_cues,
                    "cues_ms_per_frame": 1e3 * float(np.median(cue_s)),
                    "decode_ms_per_frame": decode}
    res["paper_s_per_frame_4_cores"] = {"glpso-300x20": 6.0, "glpso-100x10": 1.1}
    write_json(args.out, res)


if __name__ == "__main__":
    import swarmcap

    swarmcap.tune_openmp()  # libgomp's spin policy, before numba starts its threads
    main()
