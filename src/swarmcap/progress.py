"""One look for every long job: a rich progress bar with count, rate (items/s), elapsed, ETA."""

from __future__ import annotations

from typing import Any

from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    Task,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.text import Text


class _RateColumn(ProgressColumn):
    """Items per second since the task started (e.g. frames/s)."""

    def __init__(self, unit: str) -> None:
        super().__init__()
        self.unit = unit

    def render(self, task: Task) -> Text:
        speed = task.finished_speed or task.speed
        return Text("–" if speed is None else f"{speed:.2f} {self.unit}/s")


def progress_bar(label: str, unit: str = "frames", disable: bool = False,
                 **kw: Any) -> Progress:
    """A :class:`rich.progress.Progress` with the columns swarmcap uses everywhere."""
    return Progress(TextColumn(f"[bold]{label}[/] {{task.description}}"), BarColumn(),
                    MofNCompleteColumn(), _RateColumn(unit), TimeElapsedColumn(),
                    TextColumn("ETA"), TimeRemainingColumn(), disable=disable, **kw)
