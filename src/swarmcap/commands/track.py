"""``swarmcap track``, ``evaluate``, ``report`` and ``demo``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from swarmcap.errors import InputError, Interrupted
from swarmcap.io.frames import parse_range


def _print_errors(res: dict[str, Any], title: str) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(title=title)
    cols = ("markers", "d̄ \\[mm] (eq. 2)", "σ̄ \\[mm] (eq. 3)", "RMS \\[mm]",
            "worst frame \\[mm]")
    for col in cols:
        t.add_column(col, justify="right")
    t.add_row("all 39", f"{res['mean_error_mm']:.1f}", f"{res['sigma_mm']:.1f}",
              f"{res['rms_mm']:.1f}", f"{res['max_frame_mean_mm']:.1f}")
    for g, v in res.get("groups", {}).items():
        t.add_row(g, f"{v['mean_error_mm']:.1f}", f"{v['sigma_mm']:.1f}", f"{v['rms_mm']:.1f}",
                  f"{v['max_frame_mean_mm']:.1f}")
    Console().print(t)
    if "leg_swaps" in res:
        Console().print(f"leg swaps (≥ 3 frames): {res['leg_swaps']['swaps']}; frames over "
                        f"150 mm: {res['frames_over_150mm']}")


def _print_reference(doc: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    con = Console()
    if "3d" in doc:
        d = doc["3d"]
        t = Table(title=f"3D distance of the joint centres to {Path(d['reference']).name}")
        for col in ("joint", "mean \\[mm]", "median \\[mm]", "p95 \\[mm]", "max \\[mm]"):
            t.add_column(col, justify="right")
        for n, v in d["per_joint"].items():
            t.add_row(n, *(f"{v[k]:.1f}" if v[k] is not None else "–"
                           for k in ("mean_mm", "median_mm", "p95_mm", "max_mm")))
        con.print(t)
        mean = d["mean_mm"]
        con.print(f"{len(d['joints'])} joints: mean {mean:.1f} mm over "
                  f"{d['frames_compared']} frames; worst frame {d['worst_frame_mm']:.1f} mm; "
                  f"frames over 100 mm: {d['frames_over_100mm']}" if mean is not None
                  else "no frame to compare")
    if "2d" in doc:
        d = doc["2d"]
        t = Table(title=f"2D distance of the projected joints to the detections "
                        f"(confidence > {d['threshold']}, {d['model']})")
        for col in ("camera", "median \\[px]", "mean \\[px]", "detections"):
            t.add_column(col, justify="right")
        for n, v in d["cameras"].items():
            t.add_row(n, *(f"{v[k]:.1f}" if v[k] is not None else "–"
                           for k in ("median_px", "mean_px")), str(v["n"]))
        con.print(t)


def _run_inputs(run: Path, *more: Path | None) -> list[Path]:
    """The files a command reads from a run folder (and ``more``), which an output must never
    be."""
    files = ([p for p in run.rglob("*") if p.is_file() and "export" not in
              p.relative_to(run).parts[:1]] if run.is_dir() else [])  # RUN/export: outputs
    return files + [p for p in more if p is not None and p.is_file()]


def _our_json(path: Path) -> bool:
    """An existing ``--json`` file that an earlier ``swarmcap evaluate`` wrote (it may be
    replaced): a JSON object with the keys of an evaluation or a comparison."""
    import json

    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return False
    return isinstance(doc, dict) and bool({"mean_error_mm", "3d", "2d"} & set(doc))


def register(app: typer.Typer) -> None:
    """Add the tracking commands to the top-level app."""

    @app.command("track")
    def track_cmd(
        capture: Path = typer.Argument(..., help="Capture folder (see README: file formats)."),
        method: str | None = typer.Option(None, help="glpso (the paper's; default), pso or "
                                          "apf."),
        particles: int | None = typer.Option(None, help="PSO particles (default 300); GLPSO "
                                             "total of the paper's split (100→60+20+20, "
                                             "200→100+50+50, 300→200+50+50)."),
        iterations: int | None = typer.Option(None, help="Iterations per stage (default 20)."),
        global_particles: int | None = typer.Option(None, help="GLPSO global stage budget."),
        legs_particles: int | None = typer.Option(None, help="GLPSO legs stage budget."),
        arms_particles: int | None = typer.Option(None, help="GLPSO arms stage budget."),
        apf_layers: int | None = typer.Option(None, help="APF annealing layers (default 5)."),
        seed: int | None = typer.Option(None, help="Random seed, >= 0 (default 0; same seed → "
                                        "identical poses)."),
        threads: int | None = typer.Option(None, help="numba threads (default: all cores; "
                                           "results do not depend on it)."),
        frames: str | None = typer.Option(None, help="Frame range A:B (B exclusive)."),
        overlay_every: int | None = typer.Option(None, help="Overlay every Nth frame (0: none; "
                                                 "default 10)."),
        work_scale: float | None = typer.Option(None, help="Working resolution as a share of "
                                                "the footage's (default 0: automatic, halved "
                                                "until the larger side is at most 1280 px)."),
        calibration: Path | None = typer.Option(None, help="Calibration file to use (when the "
                                                "folder has several, or none of its own)."),
        config: Path | None = typer.Option(None, help="TOML with [tracker], [cues] and "
                                           "[fitness] tables (e.g. a run's run.toml): its "
                                           "settings replace the defaults, and only the options "
                                           "given on the command line replace its settings."),
        floor_z: float | None = typer.Option(None, "--floor-z", help="Height [m] of the floor "
                                             "the subject stands on (default: the "
                                             "calibration's 0, or what the silhouettes show "
                                             "when that is 3 cm or more above it, e.g. a treadmill "
                                             "belt)."),
        estimate_floor: bool | None = typer.Option(None, "--estimate-floor/--no-estimate-floor",
                                                   help="Without --floor-z: estimate the "
                                                   "support height from the silhouettes "
                                                   "(default on; run.toml [floor])."),
        overlay_videos: bool | None = typer.Option(None, "--overlay-videos/--no-overlay-videos",
                                                   help="With overlays, also write "
                                                   "overlays/<cam>.mp4 of every frame "
                                                   "(default on)."),
        background_from: Path | None = typer.Option(None, "--background-from", help="Clean "
                                                    "plates from another trial of the session: "
                                                    "its run folder (the plates it rebuilt) or "
                                                    "a folder of <cam>.png; aligned onto this "
                                                    "footage."),
        refine_cameras: bool | None = typer.Option(None, "--refine-cameras/"
                                                   "--no-refine-cameras", help="Without a "
                                                   "clean plate: after pass 3 (with the "
                                                   "person segmenter: pass 1), shift each "
                                                   "camera's principal point to where the "
                                                   "tracked body lies on its foreground and "
                                                   "track a pass with it "
                                                   "(RUN/calibration.toml; default on)."),
        save_masks: bool | None = typer.Option(None, "--save-masks", help="Also write the "
                                               "foreground masks the tracker used "
                                               "(RUN/masks/<cam>/)."),
        realtime: bool = typer.Option(False, "--realtime", help="Settings for live use "
                                      "(about 22 frames/s at 480x270 on 2 cores): GLPSO "
                                      "100x10, working resolution at most 480 px a side, "
                                      "the first iterations at half resolution, no "
                                      "overlays; options given replace them (README: real "
                                      "time)."),
        coarse_fraction: float | None = typer.Option(None, "--coarse-fraction", help="Score "
                                                     "this share of every PSO stage's first "
                                                     "iterations on the cues binned 2x2 "
                                                     "(0-0.9; default 0, the paper's; "
                                                     "--realtime: 0.5)."),
        live: int | None = typer.Option(None, "--live", help="Serve a live view of the "
                                        "tracking on http://127.0.0.1:PORT/ (MJPEG: a "
                                        "browser, VLC or ffplay shows it)."),
        out: Path = typer.Option(..., help="Run folder to write (new or empty; see --force, "
                                 "--resume)."),
        resume: bool = typer.Option(False, help="Continue from the run folder's checkpoint."),
        force: bool = typer.Option(False, help="Replace an existing run folder."),
        progress: bool = typer.Option(True, help="Show a progress bar."),
    ) -> None:
        """Track a capture frame by frame; write poses, markers, joints, fitness, overlays."""
        from swarmcap.io.capture import open_capture
        from swarmcap.io.outdir import check_apart, check_writable
        from swarmcap.track import RunConfig, track

        if resume and force:
            raise InputError("--resume and --force exclude each other (continue the run, or "
                             "replace it)")
        if live is not None:
            from swarmcap.config import check_range
            from swarmcap.report.live import PORTS

            check_range("port", live, PORTS, option="--live", integer=True)
        check_apart(out, [capture, calibration, config, background_from])
        check_writable(out, folder=True, what="--out")
        base = RunConfig.from_file(config) if config is not None else RunConfig()
        start, stop = parse_range(frames)
        cap = open_capture(capture, calibration)
        if realtime:
            from swarmcap.track.config import realtime_config

            base = realtime_config(base, [c.size for c in cap.rig])
        if coarse_fraction is not None:
            base = base.with_coarse_fraction(coarse_fraction)
        cfg = base.with_options(method=method, particles=particles, iterations=iterations,
                                global_particles=global_particles,
                                legs_particles=legs_particles, arms_particles=arms_particles,
                                apf_layers=apf_layers, seed=seed, threads=threads,
                                overlay_every=overlay_every, work_scale=work_scale,
                                save_masks=save_masks, overlay_videos=overlay_videos,
                                floor_z=floor_z, estimate_floor=estimate_floor,
                                refine_cameras=refine_cameras, start=start, stop=stop)
        truth = cap.truth_markers()  # read (and checked) before the work
        if truth is not None and truth.n_frames < cap.n_frames:
            raise InputError(f"{truth.source}: has {truth.n_frames} frames, the capture "
                             f"{cap.n_frames}")
        plates, record = None, None
        if background_from is not None:
            from swarmcap.cues.rebuild import plates_from_other_run
            from swarmcap.io.scaled import working_capture

            plates, rep = plates_from_other_run(
                working_capture(cap, cfg.tracker.work_scale or "auto"), background_from)
            record = {"background": {"method": "plates of another run, aligned", **rep}}
        view = None
        if live is not None:
            from swarmcap.report.live import LiveView

            view = LiveView(port=live)
            typer.echo(f"live view: {view.url}")
        try:
            res = track(cap, cfg, out, progress=progress, resume=resume, force=force,
                        plates=plates, record=record, live=view)
        except KeyboardInterrupt:  # between the frames' loops (setup, floor, stature search)
            if any(out.rglob("checkpoint.npz")):
                raise Interrupted(f"while setting up {out} (what was finished is kept in its "
                                  "checkpoints); continue with --resume") from None
            raise
        finally:
            if view is not None:
                view.close()
        typer.echo(f"wrote {out}: {len(res.frames)} frames, "
                   f"{res.timing['s_per_frame']:.3f} s/frame")
        from swarmcap.io.runfiles import read_toml_file

        if refine_cameras and "cameras_refined" not in read_toml_file(out / "run.toml",
                                                                      "run.toml"):
            import warnings

            from swarmcap.io.calibration import CalibrationWarning

            warnings.warn("--refine-cameras: the calibration is refined only on footage "
                          "without a clean plate (in 4 passes or more on rebuilt plates, or "
                          "in 2 with the person segmenter); this run used it as it is",
                          CalibrationWarning, stacklevel=1)
        from swarmcap.io.outdir import adding_to
        from swarmcap.report.html import write_run_report

        with adding_to(out):
            if truth is not None:
                from swarmcap.evaluate.run_eval import evaluate_run

                ev = evaluate_run(out)
                _print_errors(ev, f"{cfg.tracker.label()} vs truth")
            typer.echo(f"report: {write_run_report(out)}")

    @app.command("evaluate")
    def evaluate_cmd(
        run: Path = typer.Argument(..., help="Run folder written by swarmcap track."),
        truth: Path | None = typer.Option(None, help="Reference markers (.trc/.c3d) or a "
                                          "capture folder (default: the run's capture truth)."),
        reference: Path | None = typer.Option(None, help="3D keypoints to compare the joint "
                                              "centres with: a TRC with OpenPose/Pose2Sim names "
                                              "(e.g. Pose2Sim's triangulation)."),
        reference_2d: Path | None = typer.Option(None, "--reference-2d", help="Folder of "
                                                 "per-camera OpenPose JSON folders "
                                                 "(cam01_json/ …) to compare the projected "
                                                 "joints with."),
        confidence: float = typer.Option(0.3, help="--reference-2d: detections with a "
                                         "confidence at or below this are left out."),
        keypoints: str = typer.Option("auto", help="--reference-2d keypoint model: auto, "
                                      "body25b, body25, halpe26 or coco17."),
        reference_offset: int = typer.Option(0, help="Capture frame of the references' first "
                                             "frame: the TRC's Frame# 1 and the JSON files' "
                                             "frame 0 (default 0)."),
        json_out: Path | None = typer.Option(None, "--json", help="Also write the JSON here."),
    ) -> None:
        """Errors of a run in mm: against marker truth (paper eq. 2 and 3; evaluation.json,
        plots) or against others' keypoints (--reference, --reference-2d; reference.json)."""
        from swarmcap.evaluate.reference import KEYPOINT_MODELS
        from swarmcap.io.outdir import adding_to, check_new_file

        if json_out is not None:
            check_new_file(json_out, what="--json", inputs=_run_inputs(run, truth, reference,
                                                                      reference_2d),
                           ours=_our_json(json_out))
        if reference is None and reference_2d is None:
            from swarmcap.evaluate.run_eval import evaluate_run

            with adding_to(run):
                res = evaluate_run(run, truth, json_out)
            _print_errors(res, f"{run}")
            return
        if keypoints != "auto" and keypoints not in KEYPOINT_MODELS:
            raise InputError(f"--keypoints: expected auto or one of "
                             f"{', '.join(KEYPOINT_MODELS)}, got {keypoints!r}")
        from swarmcap.evaluate.reference import compare_2d, compare_3d
        from swarmcap.io.calibration import atomic_write_bytes
        from swarmcap.io.runfiles import json_text

        doc: dict[str, object] = {}
        if reference is not None:
            doc["3d"] = compare_3d(run, reference, reference_offset)
        if reference_2d is not None:
            doc["2d"] = compare_2d(run, reference_2d, confidence, keypoints,
                                   offset=reference_offset)
        text = json_text(doc)
        with adding_to(run):
            atomic_write_bytes(run / "reference.json", text.encode())
        if json_out is not None:
            atomic_write_bytes(json_out, text.encode())
        _print_reference(doc)

    @app.command("export")
    def export_cmd(
        run: Path = typer.Argument(..., help="Run folder written by swarmcap track."),
        format: str = typer.Option(..., "--format", help="bvh (Blender, animation tools), trc "
                                   "(OpenSim, Pose2Sim: markers and joints), c3d, mot (OpenSim "
                                   "storage: the 26 DOF and joint angles), json or csv."),
        out: Path | None = typer.Option(None, "--out", help="File to write (default "
                                        "RUN/export/<capture>.<ext>)."),
        units: str = typer.Option("m", "--units", help="BVH length unit: m or cm (the other "
                                  "formats have fixed units: cm with them is refused)."),
        force: bool = typer.Option(False, help="Replace an existing --out file (never a file "
                                   "of the run)."),
    ) -> None:
        """Write a run for other tools: BVH (Y up), TRC, C3D, MOT, JSON or CSV."""
        from swarmcap.io.exports import check_export_options, export, export_targets
        from swarmcap.io.outdir import adding_to, check_new_file, owned_file

        check_export_options(format, units)
        inputs = _run_inputs(run, None, None, None)
        for target in export_targets(run, format, out):  # never the run's own files
            check_new_file(target, what="--out" if out is not None else "export", force=force,
                           inputs=inputs, ours=out is None and owned_file(target))
        with adding_to(run):
            for p in export(run, format, out, units):
                typer.echo(f"wrote {p}")

    @app.command("report")
    def report_cmd(run: Path = typer.Argument(..., help="Run folder.")) -> None:
        """Write RUN/report.html (tables, plots, overlays, config)."""
        from swarmcap.io.outdir import adding_to
        from swarmcap.report.html import write_run_report

        if not (run / "run.toml").exists():
            raise InputError(f"{run}: not a run folder (no run.toml)")
        with adding_to(run):
            typer.echo(f"wrote {write_run_report(run)}")

    @app.command("demo")
    def demo_cmd(
        out: Path = typer.Option(Path("swarmcap-demo"), help="Folder for the capture and run."),
        frames: int = typer.Option(48, help="Frames of procedural walking (24 fps)."),
        particles: int | None = typer.Option(None, help="GLPSO particles (paper split; "
                                             "default the tracker's, 300)."),
        iterations: int | None = typer.Option(None, help="Iterations per stage (default the "
                                              "tracker's, 20)."),
        size: str = typer.Option("960x540", help="Image size WxH."),
        seed: int = typer.Option(0, help="Random seed (>= 0)."),
        force: bool = typer.Option(False, help="Replace an earlier demo in --out."),
    ) -> None:
        """Generate a 4-camera walking scene, track it with GLPSO, print errors, write a report."""
        from swarmcap.demo import run_demo

        try:
            res = run_demo(out, frames=frames, particles=particles, iterations=iterations,
                           size=size, seed=seed, force=force)
        except Interrupted as exc:
            raise exc.instead(f"the demo has no --resume: run it again with --force to start "
                              f"afresh, or finish its run with swarmcap track {out / 'capture'} "
                              f"--out {out / 'run'} --resume") from None
        tr = res["tracker"]
        _print_errors(res["evaluation"], f"demo: GLPSO {tr.particles}×{tr.iterations} vs truth")
        typer.echo(f"report: {res['report']}")
        typer.echo(json.dumps(res["timing"], indent=None))
