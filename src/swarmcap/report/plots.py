"""Error plots (matplotlib, Agg): error vs frame like the paper's Fig. 5, per-marker bars."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from types import ModuleType

import numpy as np
from numpy.typing import NDArray


def _plt() -> ModuleType:
    """``matplotlib.pyplot`` on the Agg backend (imported on first use: it is slow)."""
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


def plot_trajectory(xy: NDArray[np.float64], path: Path, fps: float,
                    title: str = "Pelvis trajectory, top view") -> Path:
    """The pelvis path on the floor (world X, Y [m], Z up seen from above), coloured by time."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 5), dpi=110)
    ok = np.all(np.isfinite(xy), axis=1)
    t = np.arange(len(xy)) / fps
    sc = ax.scatter(xy[ok, 0], xy[ok, 1], c=t[ok], s=8, cmap="viridis")
    ax.plot(xy[ok, 0], xy[ok, 1], color="#888", lw=0.6)
    fig.colorbar(sc, ax=ax, label="time [s]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("world X [m]")
    ax.set_ylabel("world Y [m]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_series(t: NDArray[np.float64], series: Mapping[str, NDArray[np.float64]], path: Path,
                ylabel: str, title: str, marks: Mapping[str, NDArray[np.float64]] | None = None,
                ) -> Path:
    """Lines against time [s]; ``marks`` are vertical lines at given times (lost frames …)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.4), dpi=110)
    for name, y in series.items():
        ax.plot(t, np.asarray(y, np.float64), label=name, lw=1.2)
    colours = ("#d62728", "#2ca02c", "#9467bd")
    for (name, times), col in zip((marks or {}).items(), colours, strict=False):
        for k, x in enumerate(np.asarray(times, np.float64)):
            ax.axvline(x, color=col, lw=0.8, alpha=0.7, label=name if k == 0 else None)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    if series or marks:
        ax.legend(fontsize=7, ncol=4)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
