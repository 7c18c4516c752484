"""Write ``docs/results.md``: the paper's Tables 1-3 beside ours, from finished runs.

Inputs (nothing is computed here, only gathered):

- ``--experiment DIR``: a finished ``swarmcap experiment paper ... --out DIR`` (its
  ``tables/table1.csv``, ``table2.csv``, ``table3.csv``, ``fig5.png`` and the runs'
  ``result.json``), e.g. the non-walking captures;
- ``--accuracy FILE``: ``bench/accuracy.json`` of ``benchmarks/bench_accuracy.py`` (the walking
  captures: the same grid and scoring, run by that benchmark before it became a thin call of
  the experiment);
- ``--command``: the exact command that made the experiment, for the record.

Run: ``python benchmarks/results_doc.py --experiment EXP --accuracy bench/accuracy.json
--command "..." --out docs/results.md``; ``python benchmarks/results_doc.py --update-walking``
rewrites only the walking tables of an existing page from a new ``bench/accuracy.json``.
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402

ACCURACY_COMMAND = ("OPENBLAS_NUM_THREADS=1 python benchmarks/bench_accuracy.py --out "
                    "bench/accuracy.json")
BUDGETS = [(100, 10), (200, 10), (300, 10), (100, 20), (200, 20), (300, 20)]

# Kwolek et al., the GLPSO paper (../shared/paper/glpso-paper.txt), Tables 1-3
PAPER_T1 = {  # (method, P, I) -> (seq1 d, seq1 sigma, seq2 d, seq2 sigma) [mm]
    ("pso", 100, 10): (79.41, 50.19, 82.25, 53.48), ("pso", 200, 10): (78.97, 50.20, 77.97, 48.82),
    ("pso", 300, 10): (74.54, 46.24, 77.84, 50.31), ("pso", 100, 20): (78.46, 50.10, 80.33, 47.99),
    ("pso", 200, 20): (72.32, 44.28, 77.29, 49.17), ("pso", 300, 20): (70.28, 41.69, 73.86, 45.58),
    ("glpso", 100, 10): (71.19, 33.88, 73.88, 35.58),
    ("glpso", 200, 10): (67.17, 27.83, 66.36, 25.58),
    ("glpso", 300, 10): (64.14, 25.74, 64.52, 23.86),
    ("glpso", 100, 20): (68.03, 28.31, 67.01, 27.72),
    ("glpso", 200, 20): (66.45, 28.35, 64.02, 23.19),
    ("glpso", 300, 20): (62.46, 23.77, 62.59, 22.45),
}
PAPER_T2 = {  # (marker, P, I) -> (PSO d, PSO sigma, GLPSO d, GLPSO sigma) [mm], sequence 1
    ("RKNE", 100, 20): (68.08, 59.88, 50.13, 33.18),
    ("RKNE", 300, 20): (63.01, 56.87, 44.84, 27.17),
    ("RTIB", 100, 20): (95.57, 84.72, 70.40, 44.12),
    ("RTIB", 300, 20): (93.25, 77.91, 72.39, 36.44),
}
PAPER_T3 = {(100, 10): (1.9, 1.1), (200, 10): (3.6, 2.3), (300, 10): (5.7, 3.1),
            (100, 20): (3.6, 2.1), (200, 20): (7.0, 4.5), (300, 20): (11.0, 6.0)}
"""(P, I) -> seconds per frame on 1 and 4 cores of an Intel Core i5 2.8 GHz (the paper's GLPSO
tracker in C/C++ with OpenMP, 960×540 images, image processing included)."""


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _pm(m: float, s: float) -> str:
    return f"{m:.1f} ± {s:.1f}"


def _ours_walking(acc: dict[str, Any]) -> dict[tuple[str, str, int, int], dict[str, Any]]:
    out = {}
    for cap, res in acc["results"].items():
        for label, v in res.items():
            m, b = label.split("-")
            p, i = (int(x) for x in b.split("x"))
            out[(cap, m, p, i)] = v
    return out


def table1_walking(acc: dict[str, Any]) -> list[str]:
    w = _ours_walking(acc)
    lines = ["| method | particles × it. | paper seq. 1 d̄ / σ̄ | paper seq. 2 d̄ / σ̄ | ours gait "
             "d̄ / σ̄ | ours qualisys d̄ / σ̄ |", "|---|---|---|---|---|---|"]
    for m in ("pso", "glpso"):
        for p, i in BUDGETS:
            a = PAPER_T1[(m, p, i)]
            g, q = w[("gait", m, p, i)], w[("qualisys", m, p, i)]
            lines.append(
                f"| {m.upper()} | {p} × {i} | {a[0]:.1f} / {a[1]:.1f} | {a[2]:.1f} / {a[3]:.1f} "
                f"| {_pm(g['mean_error_mm']['mean'], g['mean_error_mm']['sd'])} / "
                f"{_pm(g['sigma_mm']['mean'], g['sigma_mm']['sd'])} "
                f"| {_pm(q['mean_error_mm']['mean'], q['mean_error_mm']['sd'])} / "
                f"{_pm(q['sigma_mm']['mean'], q['sigma_mm']['sd'])} |")
    return lines


def table2_walking(acc: dict[str, Any]) -> list[str]:
    w = _ours_walking(acc)
    lines = ["| marker | particles × it. | paper PSO d̄ / σ | paper GLPSO d̄ / σ | ours gait PSO "
             "d̄ / σ | ours gait GLPSO d̄ / σ |", "|---|---|---|---|---|---|"]
    for mk in ("RKNE", "RTIB"):
        for p, i in ((100, 20), (300, 20)):
            a = PAPER_T2[(mk, p, i)]
            cells = []
            for m in ("pso", "glpso"):
                v = w[("gait", m, p, i)][mk]
                cells.append(f"{v['mean_error_mm']['mean']:.1f} / {v['sigma_mm']['mean']:.1f}")
            lines.append(f"| {mk} | {p} × {i} | {a[0]:.1f} / {a[1]:.1f} | {a[2]:.1f} / "
                         f"{a[3]:.1f} | {cells[0]} | {cells[1]} |")
    return lines


def table1_experiment(exp: Path) -> list[str]:
    rows = _rows(exp / "tables" / "table1.csv")
    caps = list(dict.fromkeys(r["capture"] for r in rows))
    head = "| method | particles × it. | " + " | ".join(f"{c} d̄ / σ̄" for c in caps) + " |"
    lines = [head, "|---|---|" + "---|" * len(caps)]
    by = {(r["capture"], r["method"], int(r["particles"]), int(r["iterations"])): r for r in rows}
    for m in ("pso", "glpso"):
        for p, i in BUDGETS:
            cells = []
            for c in caps:
                r = by.get((c, m, p, i))
                cells.append("–" if r is None else
                             f"{_pm(float(r['mean_error_mm']), float(r['mean_error_sd_mm']))} / "
                             f"{float(r['sigma_mm']):.1f}")
            lines.append(f"| {m.upper()} | {p} × {i} | " + " | ".join(cells) + " |")
    return lines


def glpso_vs_pso(exp: Path) -> tuple[list[str], dict[str, Any]]:
    """GLPSO − PSO at the largest budget per capture, with the per-seed means and where the
    difference sits (marker groups)."""
    out: dict[str, Any] = {}
    runs = [json.loads(p.read_text()) for p in sorted((exp / "runs").glob("*/*/seed*/result.json"))]
    runs = [r for r in runs if Path(r["out"]).parent.name == r["label"]]
    lines = ["| capture | PSO 300×20 d̄ (per seed) | GLPSO 300×20 d̄ (per seed) | GLPSO − PSO | "
             "arms GLPSO − PSO | legs GLPSO − PSO | torso+pelvis GLPSO − PSO |",
             "|---|---|---|---|---|---|---|"]
    for cap in dict.fromkeys(r["name"] for r in runs):
        cell = {}
        for m in ("pso", "glpso"):
            rs = sorted((r for r in runs if r["name"] == cap and r["method"] == m
                         and (r["particles"], r["iterations"]) == (300, 20)),
                        key=lambda r: r["seed"])
            cell[m] = rs
        if not cell["pso"] or not cell["glpso"]:
            continue

        def mean(rs: list[dict[str, Any]], key: str | None = None,
                 groups: tuple[str, ...] = ()) -> float:
            if key:
                return sum(r[key] for r in rs) / len(rs)
            return sum(sum(r["groups"][g] for g in groups) / len(groups) for r in rs) / len(rs)

        d = mean(cell["glpso"], "mean_error_mm") - mean(cell["pso"], "mean_error_mm")
        da = mean(cell["glpso"], groups=("arm_l", "arm_r")) - \
            mean(cell["pso"], groups=("arm_l", "arm_r"))
        dl = mean(cell["glpso"], groups=("leg_l", "leg_r")) - \
            mean(cell["pso"], groups=("leg_l", "leg_r"))
        dt = mean(cell["glpso"], groups=("torso", "pelvis")) - \
            mean(cell["pso"], groups=("torso", "pelvis"))
        per = {m: [round(r["mean_error_mm"], 1) for r in cell[m]] for m in cell}
        out[cap] = {"glpso_minus_pso_mm": d, "arms": da, "legs": dl, "torso_pelvis": dt,
                    "per_seed": per, "glpso_beats_pso": d < 0}
        lines.append(f"| {cap} | {mean(cell['pso'], 'mean_error_mm'):.1f} "
                     f"({', '.join(map(str, per['pso']))}) | "
                     f"{mean(cell['glpso'], 'mean_error_mm'):.1f} "
                     f"({', '.join(map(str, per['glpso']))}) | {d:+.1f} | {da:+.1f} | {dl:+.1f} "
                     f"| {dt:+.1f} |")
    return lines, out


def table3(exp: Path, acc: dict[str, Any]) -> list[str]:
    rows = _rows(exp / "tables" / "table3.csv")
    lines = ["| particles × it. | paper 1 core | paper 4 cores | ours GLPSO 1 thread | ours GLPSO "
             "2 threads | ours PSO 1 thread | ours PSO 2 threads |",
             "|---|---|---|---|---|---|---|"]
    t: dict[tuple[str, int, int, int], list[float]] = {}
    for r in rows:
        t.setdefault((r["method"], int(r["particles"]), int(r["iterations"]), int(r["threads"])),
                     []).append(float(r["s_per_frame"]))
    for p, i in BUDGETS:
        a = PAPER_T3[(p, i)]
        cells = []
        for m in ("glpso", "pso"):
            for th in (1, 2):
                v = t.get((m, p, i, th))
                cells.append("–" if not v else f"{sum(v) / len(v):.2f}")
        lines.append(f"| {p} × {i} | {a[0]:.1f} | {a[1]:.1f} | " + " | ".join(cells) + " |")
    return lines


def _replace_table(md: list[str], heading: str, table: list[str]) -> list[str]:
    """``md`` with the first Markdown table after ``heading`` replaced by ``table``."""
    i = md.index(heading)
    start = next(k for k in range(i + 1, len(md)) if md[k].startswith("|"))
    stop = next((k for k in range(start, len(md)) if not md[k].startswith("|")), len(md))
    return [*md[:start], *table, *md[stop:]]


def update_walking(page: Path, acc: dict[str, Any]) -> None:
    """Rewrite the walking rows of an existing page (Table 1 and Table 2, walking) from a new
    ``bench/accuracy.json``, the rest kept: the walking benchmark re-run without the
    experiment beyond walking."""
    md = page.read_text().split("\n")
    md = _replace_table(md, "## Table 1 — whole body, walking, beside the paper",
                        table1_walking(acc))
    md = _replace_table(md, "## Table 2 — the right knee and tibia markers",
                        table2_walking(acc))
    page.write_text("\n".join(md))
    print(f"updated the walking tables of {page}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    if "--update-walking" in sys.argv:
        ap.add_argument("--update-walking", action="store_true")
        ap.add_argument("--accuracy", type=Path, default=Path("bench/accuracy.json"))
        ap.add_argument("--out", type=Path, default=Path("docs/results.md"))
        a = ap.parse_args()
        update_walking(a.out, json.loads(a.accuracy.read_text()))
        return
    ap.add_argument("--experiment", type=Path, required=True)
    ap.add_argument("--accuracy", type=Path, default=Path("bench/accuracy.json"))
    ap.add_argument("--command", required=True)
    ap.add_argument("--captures-commands", nargs="*", default=[])
    ap.add_argument("--out", type=Path, default=Path("docs/results.md"))
    ap.add_argument("--explanation", type=Path, default=None,
                    help="Markdown file with the discussion of GLPSO vs PSO to include")
    args = ap.parse_args()
    acc = json.loads(args.accuracy.read_text())
    exp = args.experiment
    t3_1 = _rows(exp / "tables" / "table1.csv")
    n_seeds = max(int(r["seeds"]) for r in t3_1)
    assets = args.out.parent / "results"
    assets.mkdir(parents=True, exist_ok=True)
    for f in sorted((exp / "tables").iterdir()):
        shutil.copyfile(f, assets / f.name)
    vs_lines, vs = glpso_vs_pso(exp)
    (assets / "glpso_vs_pso.json").write_text(json.dumps(vs, indent=1) + "\n")
    mach = machine()
    md = [
        "# Results: the paper's experiments, and beyond walking",
        "",
        "Every figure here comes from finished runs of `swarmcap experiment paper` (the paper's "
        "grid: PSO and GLPSO × 100/200/300 particles × 10/20 iterations, seeds 0..K−1, each run "
        "tracked exactly as `swarmcap track` runs it and scored with the paper's eq. 2 and 3 on "
        "the 39 Plug-in Gait markers against the capture's ground truth). This file is written "
        "by `benchmarks/results_doc.py` from those runs; nothing in it is typed by hand except "
        "the discussion and the paper's own numbers (Kwolek et al., Tables 1-3).",
        "",
        "## How it was made",
        "",
        f"- Machine: {mach['platform']}, {mach['cpus']} CPUs, Python {mach['python']}, numpy "
        f"{mach['numpy']}, numba {mach['numba']}; no GPU. One numba thread per run, two runs at a "
        "time (`dask-local:2`), so the timings of Tables 1-2 runs share the machine; Table 3's "
        "2-thread column comes from extra timing runs (seed 0) in the same experiment.",
        "- Walking (`gait`: procedural walking with a U-turn, 100 frames at 24 fps; `qualisys`: "
        "the Qualisys full-body walk of `../shared/data` solved by IK, 100 frames at 60 fps; 4 "
        "cameras of the paper-like rig at 960×540, shadows and sensor noise on): "
        f"`{acc.get('command', ACCURACY_COMMAND)}`"
        f" ({acc['seeds']} seeds, `bench/accuracy.json`, the same grid and scoring).",
        *(f"  - `{r['capture']}` re-run {r['date']}: `{r['command']}` ({r['why']})."
          for r in acc.get("reruns", [])),
        f"- Beyond walking ({n_seeds} seeds):",
        "",
        "```bash",
        *args.captures_commands,
        args.command,
        "```",
        "",
        "## Table 1 — whole body, walking, beside the paper",
        "",
        "d̄ (eq. 2, mean over the 39 markers and the frames) and σ̄ (eq. 3), mean ± sd over "
        "seeds [mm]. The paper's sequences 1 and 2 are its own lab recordings (real footage, "
        "markers from its motion-capture system); ours are synthetic captures with exact truth, "
        "so the comparison says how the method behaves, not which system is more accurate on "
        "the same data.",
        "",
        *table1_walking(acc),
        "",
        "## Table 1 — whole body, beyond walking",
        "",
        "Captures (48 frames at 24 fps each, same rig and rendering): `hop` (CMU motion-capture "
        "database subject 131 trial 3, a hop, from 5 s in), `squat` (bodyweight squats), `jump` "
        "(countermovement jumps with an arm swing), `arms` (arm raises forward, sideways and "
        "overhead, trunk turning), `turn` (turning on the spot in steps). d̄ mean ± sd over seeds "
        "/ σ̄ [mm].",
        "",
        *table1_experiment(exp),
        "",
        "## Table 2 — the right knee and tibia markers",
        "",
        "Walking (`gait`), beside the paper's sequence 1 (d̄ / σ, mean over seeds [mm]); the "
        "non-walking captures' rows are in [`results/table2.md`](results/table2.md) (all "
        "tables of the experiment, also as CSV, are in [`results/`](results/)).",
        "",
        *table2_walking(acc),
        "",
        "## Table 3 — time per frame [s]",
        "",
        "The paper: its C/C++ tracker on an Intel Core i5 2.8 GHz, 1 and 4 cores, image "
        "processing included. Ours: mean over the runs of all captures of the experiment at "
        "960×540 with 4 cameras, cues and decoding included, on this 2-core machine (1 thread: "
        "two runs shared the machine; 2 threads: extra timing runs, also beside one other run).",
        "",
        *table3(exp, acc),
        "",
        "## Fig. 5 — error against frame",
        "",
        "GLPSO and PSO at 300 × 20, d̄ per frame, mean over seeds, one panel per capture:",
        "",
        "![Fig. 5](results/fig5.png)",
        "",
        "## GLPSO against PSO beyond walking",
        "",
        "At 300 × 20, mean over seeds, and where the difference sits (marker groups) [mm]:",
        "",
        *vs_lines,
        "",
    ]
    if args.explanation is not None:
        md += [args.explanation.read_text().rstrip(), ""]
    args.out.write_text("\n".join(md))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
