"""Error plots (matplotlib, Agg): error vs frame like the paper's Fig. 5, per-marker bars."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray


def _plt():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def plot_error_curves(curves: Mapping[str, NDArray[np.float64]], path: Path,
                      title: str = "Marker error vs frame", fps: float | None = None) -> Path:
    """Line plot of per-frame errors [mm]; one line per named curve (e.g. body part)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.6), dpi=110)
    for name, y in curves.items():
        y = np.asarray(y, dtype=np.float64)
        ax.plot(np.arange(y.size), y, label=name, lw=1.3)
    ax.set_xlabel("frame" + (f" ({fps:g} fps)" if fps else ""))
    ax.set_ylabel("error [mm]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8, ncol=min(4, max(1, len(curves))))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_marker_bars(names: Sequence[str], mean_mm: NDArray[np.float64],
                     sigma_mm: NDArray[np.float64], path: Path,
                     title: str = "Per-marker error (eq. 2) ± σ (eq. 3)") -> Path:
    """Bar chart of each marker's mean error with its standard deviation [mm]."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 3.6), dpi=110)
    x = np.arange(len(names))
    ax.bar(x, mean_mm, yerr=sigma_mm, color="#4c72b0", ecolor="#333", capsize=2)
    ax.set_xticks(x)
    ax.set_xticklabels(names, rotation=90, fontsize=7)
    ax.set_ylabel("error [mm]")
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
