"""The paper's experiment grid: PSO and GLPSO × particles × iterations × seeds on captures with
ground truth, and its Tables 1-3 and Fig. 5 (``swarmcap experiment paper``).

One task = one run: :func:`run_one` tracks a capture with one configuration and seed, computes
the marker errors (paper eq. 2 and 3) and writes ``<out>/runs/<capture>/<method>-<P>x<I>/
seed<k>/`` with ``result.json`` written atomically last.  A run whose ``result.json`` exists is
not recomputed (resume = rerun the same command).  The tasks go through
:func:`swarmcap.batch.schedule.run_tasks` (in-process or Dask ``distributed``); each sets its
own numba threads, so the tables do not depend on the scheduler.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from swarmcap.batch.schedule import earlier_result, finished, fresh_folder, write_result
from swarmcap.errors import InputError

__all__ = ["PAPER_ITERATIONS", "PAPER_PARTICLES", "RunSpec", "grid", "run_experiment",
           "run_one", "write_tables"]

PAPER_PARTICLES = (100, 200, 300)
PAPER_ITERATIONS = (10, 20)
METHODS = ("pso", "glpso")
RESULT = "result.json"
TABLE2_MARKERS = ("RKNE", "RTIB")


@dataclass(frozen=True)
class RunSpec:
    """One run of the grid (picklable: it travels to Dask workers)."""

    capture: str  # absolute path of the capture folder
    name: str  # the capture's name in the tables
    method: str
    particles: int
    iterations: int
    seed: int
    threads: int
    start: int | None
    stop: int | None
    out: str  # the run's folder: result.json and run/
    coarse_fraction: float = 0.0  # GLPSOConfig.coarse_fraction (0: the paper's schedule)

    @property
    def label(self) -> str:
        return f"{self.method}-{self.particles}x{self.iterations}{coarse_tag(self.coarse_fraction)}"


def coarse_tag(fraction: float) -> str:
    """``-c<F>`` (F % of every stage's iterations at half resolution) for a run's label and
    folder; "" for the paper's schedule (0)."""
    return f"-c{round(100 * fraction)}" if fraction else ""


def run_folder(out: Path, name: str, method: str, particles: int, iterations: int, seed: int,
               threads: int, main_threads: int, coarse_fraction: float = 0.0) -> Path:
    """``out/runs/<capture>/<method>-<P>x<I>[-c<F>][-t<N>]/seed<k>`` (``-c<F>``: F % of the
    iterations coarse; ``-t<N>``: timing runs)."""
    tag = coarse_tag(coarse_fraction) + ("" if threads == main_threads else f"-t{threads}")
    from swarmcap.paths import inside

    return inside(out / "runs", name, what="capture") / f"{method}-{particles}x{iterations}{tag}" \
        / f"seed{seed}"


def grid(captures: Sequence[Path], out: Path, *, seeds: int, particles: Sequence[int],
         iterations: Sequence[int], methods: Sequence[str] = METHODS,
         frames: tuple[int | None, int | None] = (None, None),
         threads: Sequence[int] = (1,),
         budgets: Sequence[tuple[int, int]] | None = None,
         coarse_fraction: float = 0.0) -> list[RunSpec]:
    """The runs of the grid, seed-major (every finished seed is a full comparison).

    ``coarse_fraction``: every run scores that share of each stage's first iterations at half
    resolution (``GLPSOConfig.coarse_fraction``; 0, the paper's schedule).

    The budgets are ``particles × iterations`` (every pair), or the given ``budgets`` pairs
    ``(particles, iterations)``.  ``threads[0]`` is the thread count of every run; each
    further count adds one timing run (seed 0) per capture, method and budget for Table 3.
    """
    pairs_pi = list(budgets) if budgets is not None else [(p, i) for i in iterations
                                                          for p in particles]
    names = [Path(c).resolve().name for c in captures]
    if len(set(names)) != len(names):
        raise InputError(f"--captures: two captures have the same folder name ({names})")
    for m in methods:
        if m not in METHODS:
            raise InputError(f"--methods: expected pso or glpso, got {m!r}")
    if seeds < 1 or not pairs_pi or not threads:
        raise InputError("the grid is empty (--seeds >= 1, --particles, --iterations)")
    for c in captures:
        if not (Path(c) / "truth" / "markers.trc").is_file():
            raise InputError(f"{c}: no truth/markers.trc (the experiment needs captures with "
                             "ground truth, e.g. from swarmcap synth)")
    main = threads[0]
    pairs = list(zip(captures, names, strict=True))
    from swarmcap.track import TrackerConfig

    for m in methods:  # bad settings are usage errors now, not failed tasks later
        for p, i in pairs_pi:
            for th in threads:
                TrackerConfig().with_options(method=m, particles=int(p), iterations=int(i),
                                             threads=int(th), seed=seeds - 1,
                                             start=frames[0], stop=frames[1])

    def spec(cap: Path, name: str, m: str, p: int, i: int, s: int, th: int) -> RunSpec:
        return RunSpec(str(Path(cap).resolve()), name, m, int(p), int(i), s, int(th),
                       frames[0], frames[1],
                       str(run_folder(out.resolve(), name, m, p, i, s, th, main,
                                      coarse_fraction)), float(coarse_fraction))

    specs = [spec(c, n, m, p, i, s, main) for s in range(seeds) for c, n in pairs
             for p, i in pairs_pi for m in methods]
    specs += [spec(c, n, m, p, i, 0, th) for th in threads[1:] for c, n in pairs
              for p, i in pairs_pi for m in methods]
    return specs


def run_one(spec: RunSpec) -> dict[str, Any]:
    """Track and evaluate one run; idempotent (a finished run's result.json is returned)."""
    folder = Path(spec.out)
    done = folder / RESULT
    if (earlier := finished(done)) is not None:
        return earlier
    from swarmcap.evaluate.run_eval import evaluate_run
    from swarmcap.io.capture import open_capture
    from swarmcap.track import RunConfig, track

    cfg = RunConfig().with_options(method=spec.method, particles=spec.particles,
                                   iterations=spec.iterations, seed=spec.seed,
                                   threads=spec.threads, overlay_every=0, start=spec.start,
                                   stop=spec.stop, overlay_videos=False,
                                   checkpoint_every=100000)
    if spec.coarse_fraction:
        cfg = cfg.with_coarse_fraction(spec.coarse_fraction)
    cap = open_capture(spec.capture)
    run = folder / "run"
    fresh_folder(run)
    t0 = time.perf_counter()
    res = track(cap, cfg, run, progress=False, force=True)
    wall = time.perf_counter() - t0
    from swarmcap.io.outdir import adding_to

    with adding_to(run):
        ev = evaluate_run(run, plots=False)
    pm = ev["per_marker"]
    poses = np.ascontiguousarray(res.poses, dtype=np.float64)
    doc = {**asdict(spec), "label": spec.label,
           "mean_error_mm": ev["mean_error_mm"], "sigma_mm": ev["sigma_mm"],
           "rms_mm": ev["rms_mm"], "leg_swaps": ev.get("leg_swaps", {}).get("swaps"),
           "frames_over_150mm": ev["frames_over_150mm"],
           "max_frame_mean_mm": ev["max_frame_mean_mm"],
           **{mk: pm.get(mk) for mk in TABLE2_MARKERS},
           "groups": {g: v["mean_error_mm"] for g, v in ev["groups"].items()},
           "frames": ev["frames"], "frame_mean_mm": ev["frame_mean_mm"],
           "s_per_frame": res.timing["s_per_frame"], "wall_s": wall,
           "poses_sha256": hashlib.sha256(poses.tobytes()).hexdigest()}
    write_result(done, doc)
    return doc


def run_experiment(specs: Sequence[RunSpec], out: Path, scheduler: Any = "local", *,
                   on_result: Callable[[dict[str, Any]], None] | None = None,
                   ) -> list[dict[str, Any]]:
    """Run the grid's unfinished runs on ``scheduler``, then write ``out/tables/``.

    Returns every run's result (finished before or now), in ``specs`` order.
    """
    from swarmcap.batch.schedule import run_tasks
    from swarmcap.io.outdir import check_apart, writing

    check_apart(out, [s.capture for s in specs])
    check_rerun(specs)
    with writing(out):
        todo = [s for s in specs if not (Path(s.out) / RESULT).is_file()]
        run_tasks(run_one, todo, scheduler, on_result=on_result)
        rows = [run_one(s) for s in specs]  # all finished now: read back
        write_tables(rows, Path(out) / "tables")
    return rows


def check_rerun(specs: Sequence[RunSpec]) -> None:
    """Refuse a rerun whose finished runs were made with other settings (another frame range,
    coarse fraction, capture …): their results would be tabulated as this grid's.

    Raises
    ------
    InputError
        Naming the run's folder and the settings that differ.
    """
    for spec in specs:
        earlier = earlier_result(Path(spec.out) / RESULT, "run")
        if earlier is None:
            continue
        diffs = [f"{k}: {earlier.get(k, '(not recorded)')!r} → {v!r}"
                 for k, v in asdict(spec).items() if earlier.get(k) != v]
        if diffs:
            raise InputError(f"{Path(spec.out)}: a finished run of other settings ("
                             + "; ".join(diffs[:4]) + "); use another --out (finished runs "
                             "are reused, never mixed with other settings)")


def _agg(values: Sequence[Any]) -> dict[str, float]:
    from swarmcap.evaluate.metrics import aggregate

    return aggregate([float(v) for v in values if v is not None])


def _pm(a: dict[str, float], digits: int = 1) -> str:
    if not np.isfinite(a["mean"]):
        return "–"
    return f"{a['mean']:.{digits}f} ± {a['sd']:.{digits}f}"


def _groups(rows: Sequence[dict[str, Any]], keys: Sequence[str]) -> dict[tuple[Any, ...],
                                                                           list[dict[str, Any]]]:
    out: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in rows:
        out.setdefault(tuple(r[k] for k in keys), []).append(r)
    return out


def _write(folder: Path, stem: str, header: Sequence[str], csv_rows: list[list[Any]],
           md_header: Sequence[str], md_rows: list[list[str]], title: str) -> None:
    import csv
    import io

    from swarmcap.io.calibration import atomic_write_bytes

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in csv_rows:
        w.writerow([f"{v:.6g}" if isinstance(v, float) else v for v in row])
    atomic_write_bytes(folder / f"{stem}.csv", buf.getvalue().encode())
    lines = [f"# {title}", "", "| " + " | ".join(md_header) + " |",
             "|" + "---|" * len(md_header)]
    lines += ["| " + " | ".join(r) + " |" for r in md_rows]
    atomic_write_bytes(folder / f"{stem}.md", ("\n".join(lines) + "\n").encode())


def write_tables(rows: Sequence[dict[str, Any]], folder: Path) -> list[Path]:
    """Tables 1-3 (``.csv``, ``.md``) and ``fig5.png`` of the runs' results into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    main = [r for r in rows if Path(r["out"]).parent.name == r["label"]]
    main_threads = main[0]["threads"] if main else 1
    key = ("name", "method", "particles", "iterations")
    t1c, t1m = [], []
    for (cap, m, p, i), rs in _groups(main, key).items():
        d, s = _agg([r["mean_error_mm"] for r in rs]), _agg([r["sigma_mm"] for r in rs])
        t1c.append([cap, m, p, i, d["n"], d["mean"], d["sd"], s["mean"], s["sd"]])
        t1m.append([cap, m.upper(), f"{p}×{i}", str(d["n"]), _pm(d), _pm(s)])
    _write(folder, "table1", ["capture", "method", "particles", "iterations", "seeds",
                              "mean_error_mm", "mean_error_sd_mm", "sigma_mm", "sigma_sd_mm"],
           t1c, ["capture", "method", "budget", "seeds", "d̄ [mm]", "σ̄ [mm]"], t1m,
           "Table 1: mean marker error d̄ (eq. 2) and its deviation σ̄ (eq. 3), mean ± sd "
           "over seeds")
    t2c, t2m = [], []
    for (cap, m, p, i), rs in _groups(main, key).items():
        for mk in TABLE2_MARKERS:
            d = _agg([(r[mk] or {}).get("mean_error_mm") for r in rs])
            s = _agg([(r[mk] or {}).get("sigma_mm") for r in rs])
            t2c.append([cap, m, p, i, mk, d["n"], d["mean"], d["sd"], s["mean"], s["sd"]])
            t2m.append([cap, m.upper(), f"{p}×{i}", mk, _pm(d), _pm(s)])
    _write(folder, "table2", ["capture", "method", "particles", "iterations", "marker", "seeds",
                              "mean_error_mm", "mean_error_sd_mm", "sigma_mm", "sigma_sd_mm"],
           t2c, ["capture", "method", "budget", "marker", "d̄ [mm]", "σ [mm]"], t2m,
           "Table 2: errors of the right knee (RKNE) and right tibia (RTIB) markers")
    t3c, t3m = [], []
    for (cap, m, p, i, th), rs in sorted(_groups(rows, (*key, "threads")).items()):
        t = _agg([r["s_per_frame"] for r in rs])
        t3c.append([cap, m, p, i, th, t["n"], t["mean"], t["sd"]])
        t3m.append([cap, m.upper(), f"{p}×{i}", str(th), str(t["n"]), _pm(t, 3)])
    _write(folder, "table3", ["capture", "method", "particles", "iterations", "threads", "runs",
                              "s_per_frame", "s_per_frame_sd"], t3c,
           ["capture", "method", "budget", "threads", "runs", "time per frame [s]"], t3m,
           f"Table 3: time per frame (numba threads per run; {main_threads} for Tables 1-2)")
    fig = folder / "fig5.png"
    _fig5(main, fig)
    return [folder / f"table{k}.{e}" for k in (1, 2, 3) for e in ("csv", "md")] + [fig]


def _fig5(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """Error against frame (mean over markers, then over seeds), GLPSO vs PSO at the largest
    budget, one panel per capture."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    caps = sorted({r["name"] for r in rows})
    fig, axes = plt.subplots(len(caps) or 1, 1, figsize=(8, 2.6 * max(1, len(caps))),
                             squeeze=False)
    for ax, cap in zip(axes[:, 0], caps, strict=False):
        rc = [r for r in rows if r["name"] == cap]
        p, i = max((r["particles"], r["iterations"]) for r in rc)
        for m, style in (("glpso", "-"), ("pso", "--")):
            rs = [r for r in rc if r["method"] == m and (r["particles"], r["iterations"])
                  == (p, i)]
            if not rs:
                continue
            curves = np.array([[np.nan if v is None else v for v in r["frame_mean_mm"]]
                               for r in rs], dtype=np.float64)
            with np.errstate(all="ignore"):
                mean = np.nanmean(curves, axis=0)
            ax.plot(rs[0]["frames"], mean, style, label=f"{m.upper()} {p}×{i} "
                    f"({len(rs)} seeds)")
        ax.set_title(cap)
        ax.set_ylabel("d̄ per frame [mm]")
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("frame")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    tmp.replace(path)
