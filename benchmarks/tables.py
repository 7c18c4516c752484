"""Markdown tables for the README from the benchmark JSON files (nothing is measured here).

Run: ``python benchmarks/tables.py [--accuracy bench/accuracy.json] [--track bench/track.json]``
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

BUDGETS = ["100x10", "200x10", "300x10", "100x20", "200x20", "300x20"]


def _ms(v: dict[str, Any]) -> str:
    return f"{v['mean']:.1f} ± {v['sd']:.1f}"


def _pairs(sec: dict[str, Any], budgets: list[str]) -> list[tuple[str, str, Any, Any]]:
    """``(capture, budget, pso, glpso)`` entries of a results section, where both ran."""
    return [(cap, b, res[f"pso-{b}"], res[f"glpso-{b}"]) for cap, res in sec.items()
            for b in budgets if f"pso-{b}" in res and f"glpso-{b}" in res]


def accuracy_table(doc: dict[str, Any]) -> str:
    """One row per capture and budget: PSO and GLPSO d̄, σ̄ (mean ± sd over seeds), swaps."""
    lines = ["| capture | budget | PSO d̄ [mm] | PSO σ̄ [mm] | GLPSO d̄ [mm] | GLPSO σ̄ [mm] "
             "| leg swaps PSO / GLPSO | seeds |", "|---|---|---|---|---|---|---|---|"]
    for cap, b, p, g in _pairs(doc["results"], BUDGETS):
        n = min(len(p["per_seed"]), len(g["per_seed"]))
        lines.append(f"| {cap} | {b} | {_ms(p['mean_error_mm'])} | {_ms(p['sigma_mm'])} "
                     f"| {_ms(g['mean_error_mm'])} | {_ms(g['sigma_mm'])} "
                     f"| {p['leg_swaps']['mean']:.1f} / {g['leg_swaps']['mean']:.1f} | {n} |")
    return "\n".join(lines)


def holdout_table(doc: dict[str, Any], budget: str = "300x20") -> str:
    """Hold-out subjects: PSO and GLPSO d̄ / σ̄ and leg swaps (one seed)."""
    lines = ["| hold-out subject | PSO d̄ / σ̄ [mm] | GLPSO d̄ / σ̄ [mm] | leg swaps PSO / GLPSO |",
             "|---|---|---|---|"]
    for cap, _, p, g in _pairs(doc.get("holdout", {}), [budget]):
        lines.append(f"| {cap.removeprefix('holdout_')} "
                     f"| {p['mean_error_mm']['mean']:.1f} / {p['sigma_mm']['mean']:.1f} "
                     f"| {g['mean_error_mm']['mean']:.1f} / {g['sigma_mm']['mean']:.1f} "
                     f"| {p['leg_swaps']['mean']:.0f} / {g['leg_swaps']['mean']:.0f} |")
    return "\n".join(lines)


def worst_frames(doc: dict[str, Any], label: str = "glpso-300x20") -> str:
    """Worst per-frame mean marker error of ``label`` over seeds, per capture."""
    parts = []
    for cap, res in doc["results"].items():
        if label in res:
            worst = max(r["max_frame_mean_mm"] for r in res[label]["per_seed"])
            over = sum(r["frames_over_150mm"] for r in res[label]["per_seed"])
            parts.append(f"{cap}: worst frame {worst:.0f} mm, {over} frames > 150 mm")
    return "; ".join(parts)


def track_table(doc: dict[str, Any]) -> str:
    """Frames per second and seconds per frame of each setting and footage (cues and decoding
    included), with the fitness and cue shares."""
    lines = ["| size | setting | footage | s/frame | frames/s | fitness | cues |",
             "|---|---|---|---|---|---|---|"]
    for size in ("480x270", "960x540"):
        for tag, sec in doc.get(size, {}).items():
            for label, v in sec.items():
                if not isinstance(v, dict):
                    continue
                lines.append(f"| {size} | {label} | {tag} | {v['wall_s_per_frame']:.3f} s "
                             f"| {v['fps']:.1f} | {v['fitness_ms']:.0f} ms "
                             f"| {v['cues_ms']:.1f} ms |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--accuracy", type=Path, default=Path("bench/accuracy.json"))
    ap.add_argument("--track", type=Path, default=Path("bench/track.json"))
    args = ap.parse_args()
    if args.accuracy.exists():
        acc = json.loads(args.accuracy.read_text())
        print(accuracy_table(acc), "\n")
        print(worst_frames(acc), "\n")
        print(holdout_table(acc), "\n")
        print("GLPSO beats PSO:", acc.get("glpso_beats_pso"), "\n")
    if args.track.exists():
        print(track_table(json.loads(args.track.read_text())))


if __name__ == "__main__":
    main()
