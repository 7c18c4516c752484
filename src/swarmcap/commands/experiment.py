"""``swarmcap experiment paper`` (the paper's grid, Tables 1-3, Fig. 5) and ``swarmcap batch``
(every trial of a session), scheduled in-process or on Dask ``distributed``."""

from __future__ import annotations

from pathlib import Path

import typer

from swarmcap.errors import InputError, Interrupted
from swarmcap.io.frames import parse_range

SCHEDULER_HELP = ("local (in this process, one run after another), dask-local:N (a Dask "
                  "LocalCluster of N single-thread worker processes) or the address of a Dask "
                  "scheduler (tcp://host:8786; its workers must see the same paths).")

MULTI_VALUE = ("--captures", "--particles", "--iterations", "--methods", "--threads")
"""Options of ``experiment paper`` that take several values after one flag."""


def spread_multi_values(argv: list[str]) -> list[str]:
    """``experiment paper --captures A B --seeds 2`` → ``--captures A --captures B --seeds 2``
    (click options take one value per flag; the paper's grid reads better with several)."""
    if argv[:2] != ["experiment", "paper"]:
        return argv
    out: list[str] = []
    flag: str | None = None
    for a in argv:
        if a.startswith("-"):
            flag = a if a in MULTI_VALUE else None
            out.append(a)
        elif flag is not None and out[-1] != flag:
            out += [flag, a]
        else:
            out.append(a)
    return out


app = typer.Typer(help="Experiments of the paper, run on captures with ground truth.",
                  no_args_is_help=True)


@app.command("paper")
def paper(
    captures: list[Path] = typer.Option(..., "--captures", help="Capture folders with "
                                        "ground truth (e.g. from swarmcap synth)."),
    seeds: int = typer.Option(..., "--seeds", min=1, help="Seeds 0..K-1 per setting."),
    out: Path = typer.Option(..., "--out", help="Experiment folder (runs/, tables/)."),
    particles: list[int] = typer.Option([100, 200, 300], "--particles",
                                        help="Particle budgets (default the paper's)."),
    iterations: list[int] = typer.Option([10, 20], "--iterations",
                                         help="Iterations per stage (default the paper's)."),
    methods: list[str] = typer.Option(["pso", "glpso"], "--methods", help="pso and/or glpso."),
    frames: str | None = typer.Option(None, "--frames", help="Frame range A:B of every "
                                      "capture (B exclusive)."),
    threads: list[int] = typer.Option([1], "--threads", help="numba threads per run; more "
                                      "than one value (e.g. 1 2): the first is used for the "
                                      "grid, each other adds a timing run (seed 0) per "
                                      "setting for Table 3."),
    scheduler: str = typer.Option("local", "--scheduler", help=SCHEDULER_HELP),
) -> None:
    """The paper's grid: PSO and GLPSO × particles × iterations × seeds; writes
    OUT/runs/<capture>/<method>-<P>x<I>/seed<k>/ and OUT/tables/ (table1-3 .csv/.md,
    fig5.png).  Finished runs are not recomputed: rerun the same command to resume."""
    from swarmcap.batch.schedule import check_scheduler
    from swarmcap.evaluate.experiment import grid, run_experiment
    from swarmcap.io.outdir import check_apart, check_writable

    for c in captures:
        if not c.is_dir():
            raise InputError(f"--captures {c}: capture folder not found")
    if any(t < 1 for t in threads):
        raise InputError(f"--threads: expected counts >= 1, got {threads}")
    scheduler = check_scheduler(scheduler)
    check_apart(out, captures)
    check_writable(out, folder=True, what="--out")
    specs = grid(captures, out, seeds=seeds, particles=particles, iterations=iterations,
                 methods=methods, frames=parse_range(frames), threads=threads)
    todo = sum(1 for s in specs if not (Path(s.out) / "result.json").is_file())
    typer.echo(f"{len(specs)} runs, {len(specs) - todo} already done; scheduler {scheduler}",
               err=True)

    def said(r: dict[str, object]) -> None:
        n = r["threads"]
        threads = f"{n} thread" + ("" if n == 1 else "s")
        typer.echo(f"{r['name']} {r['label']} seed {r['seed']} ({threads}): "
                   f"d̄ {r['mean_error_mm']:.1f} mm, σ̄ {r['sigma_mm']:.1f} mm, "
                   f"{r['s_per_frame']:.3f} s/frame", err=True)

    run_experiment(specs, out, scheduler, on_result=said)
    typer.echo(f"wrote {out / 'tables'}: table1, table2, table3 (.csv, .md), fig5.png")


def register(root: typer.Typer) -> None:
    """Add ``experiment`` and ``batch`` to the top-level app."""
    root.add_typer(app, name="experiment")

    @root.command("batch")
    def batch(
        session: Path = typer.Argument(..., help="A session folder whose subfolders are trials "
                                       "(Pose2Sim-style), or a folder of capture folders."),
        out: Path = typer.Option(..., "--out", help="Folder for OUT/<trial>/ runs and "
                                 "OUT/summary.csv/.md."),
        scheduler: str = typer.Option("local", "--scheduler", help=SCHEDULER_HELP),
        config: Path | None = typer.Option(None, help="TOML with [tracker], [cues] and "
                                           "[fitness] tables (e.g. a run's run.toml)."),
        calibration: Path | None = typer.Option(None, help="Calibration file every trial "
                                                "uses (when the session has several, as "
                                                "swarmcap track --calibration)."),
        method: str | None = typer.Option(None, help="glpso (default), pso or apf."),
        particles: int | None = typer.Option(None, help="Particles (default 300)."),
        iterations: int | None = typer.Option(None, help="Iterations per stage (default 20)."),
        seed: int | None = typer.Option(None, help="Random seed, >= 0 (default 0)."),
        threads: int | None = typer.Option(None, help="numba threads per trial (default 1)."),
        frames: str | None = typer.Option(None, help="Frame range A:B of every trial."),
        overlay_every: int | None = typer.Option(None, help="Overlay every Nth frame (0: none; "
                                                 "default 10)."),
    ) -> None:
        """Track every trial of a session with one configuration (finished trials are
        skipped: rerun to resume); writes OUT/<trial>/ and OUT/summary.csv, summary.md."""
        from swarmcap.batch.schedule import check_scheduler
        from swarmcap.batch.session import run_batch
        from swarmcap.io.outdir import check_apart, check_writable
        from swarmcap.track import RunConfig

        sched = check_scheduler(scheduler)
        check_apart(out, [session])
        check_writable(out, folder=True, what="--out")
        base = RunConfig.from_file(config) if config is not None else RunConfig()
        start, stop = parse_range(frames)
        cfg = base.with_options(method=method, particles=particles, iterations=iterations,
                                seed=seed, threads=threads if threads is not None else
                                (base.tracker.threads or 1), overlay_every=overlay_every,
                                start=start, stop=stop)
        def said(r: dict[str, object]) -> None:
            typer.echo(f"{r['trial']}: {r['frames']} frames, {r['lost_frames']} lost, "
                       f"{r['wall_s']:.1f} s", err=True)

        try:
            run_batch(session, out, cfg, sched, on_result=said, calibration=calibration)
        except Interrupted as exc:
            raise exc.instead(f"batch has no --resume: the trials finished so far are kept in "
                              f"{out}; run the same command again to track the others (the "
                              "interrupted trial starts afresh)") from None
        typer.echo(f"wrote {out / 'summary.csv'} and {out / 'summary.md'}")
