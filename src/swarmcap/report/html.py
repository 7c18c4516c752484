"""A self-contained HTML report of one tracking run (error tables, plots, overlays, config).

Images are referenced by relative path (they live in the run folder), so the report folder can
be zipped and opened anywhere.
"""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

from swarmcap.errors import InputError
from swarmcap.io.calibration import atomic_write_bytes
from swarmcap.io.runfiles import read_json_file, read_toml_file

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:2em auto;
max-width:1100px;color:#222;padding:0 1em}
h1{font-size:1.6em}h2{border-bottom:1px solid #ddd;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0}td,th{border:1px solid #ccc;padding:.25em .6em;
text-align:right}th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}
img{max-width:100%;border:1px solid #ddd;margin:.3em 0}.small{color:#666;font-size:.9em}
pre{background:#f7f7f7;padding:.8em;overflow:auto;font-size:.85em}
"""


def _num(x: Any, nd: int = 1) -> str:
    if x is None:
        return "–"
    try:
        return f"{float(x):.{nd}f}"
    except (TypeError, ValueError):
        return html.escape(str(x))


def _table(header: list[str], rows: list[list[str]]) -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{th}</tr>{body}</table>"


def write_run_report(run_dir: Path) -> Path:
    """Write ``run_dir/report.html`` from the files of a run folder.

    Uses ``run.toml`` (config, timings), ``evaluation.json`` (if evaluated), ``fitness.csv``,
    ``plots/*.png`` and ``overlays/*.png``.  Missing pieces are left out with a note.
    """
    run_dir = Path(run_dir)
    parts: list[str] = []
    run: dict[str, Any] = {}
    if (run_dir / "run.toml").exists():
        run = read_toml_file(run_dir / "run.toml", "run.toml")
    tr, cap, tim = (run.get(k, {}) for k in ("tracker", "capture", "timing"))
    if not all(isinstance(t, dict) for t in (tr, cap, tim)):
        raise InputError(f"{run_dir / 'run.toml'}: not a run.toml written by swarmcap track "
                         "(tracker, capture and timing must be tables)")
    capture_name = Path(str(cap.get("path", ""))).name or run_dir.name
    title = f"swarmcap run — {capture_name}"
    parts.append(f"<h1>{html.escape(title)}</h1>")
    parts.append("<p class=small>" + html.escape(
        f"capture {cap.get('path', '?')} · method {tr.get('method', '?')} · particles "
        f"{tr.get('particles', '?')} · iterations {tr.get('iterations', '?')} · seed "
        f"{tr.get('seed', '?')} · {int(tim.get('frames', 0))} frames in "
        f"{_num(tim.get('total_s'), 1)} s ({_num(tim.get('s_per_frame'), 3)} s/frame)") + "</p>")
    parts.append("<p class=small>Model colours in the overlays: <b style='color:#28c8e6'>"
                 "cyan</b> the subject's left side, <b style='color:#e6c828'>yellow</b> the "
                 "right side, <b style='color:#c83cc8'>magenta</b> the trunk and head; a thin "
                 "white body, where drawn, is the ground truth.</p>")

    ev_path = run_dir / "evaluation.json"
    if ev_path.exists():
        ev = read_json_file(ev_path, "evaluation.json")
        if not isinstance(ev, dict) or not all(isinstance(ev.get(k, {}), dict)
                                               for k in ("groups", "per_marker", "leg_swaps")):
            raise InputError(f"{ev_path}: not an evaluation written by swarmcap evaluate "
                             "(expected a JSON object with groups, per_marker)")
        parts.append("<h2>Accuracy (paper eq. 2 and 3)</h2>")
        rows = [["all 39 markers", _num(ev.get("mean_error_mm")), _num(ev.get("sigma_mm")),
                 _num(ev.get("rms_mm")), _num(ev.get("max_frame_mean_mm"))]]
        for g, v in ev.get("groups", {}).items():
            rows.append([html.escape(g), _num(v.get("mean_error_mm")), _num(v.get("sigma_mm")),
                         _num(v.get("rms_mm")), _num(v.get("max_frame_mean_mm"))])
        parts.append(_table(["markers", "d̄ [mm]", "σ̄ [mm]", "RMS [mm]", "worst frame [mm]"],
                            rows))
        if "leg_swaps" in ev:
            ls = ev["leg_swaps"]
            parts.append(f"<p>Leg swaps (≥ 3 frames): <b>{ls.get('swaps')}</b>"
                         f" (frames swapped: {ls.get('swapped_frames')})</p>")
        pm = ev.get("per_marker", {})
        if pm:
            parts.append("<details><summary>Per-marker errors</summary>" + _table(
                ["marker", "d̄_i [mm]", "σ_i [mm]"],
                [[html.escape(k), _num(v.get("mean_error_mm")), _num(v.get("sigma_mm"))]
                 for k, v in pm.items()]) + "</details>")
    else:
        parts.append("<h2>Accuracy</h2><p>No ground truth evaluated for this run "
                     "(<code>swarmcap evaluate RUN --truth ...</code>).</p>")

    parts.extend(_reference_section(run_dir))
    parts.extend(_tracking_section(run_dir, run))
    _run_plots(run_dir, run)
    plots = sorted((run_dir / "plots").glob("*.png")) if (run_dir / "plots").exists() else []
    if plots:
        parts.append("<h2>Plots</h2>")
        for p in plots:
            parts.append(_img(p, p.stem))
    ov = sorted((run_dir / "overlays").glob("*.png")) if (run_dir / "overlays").exists() else []
    vids = sorted((run_dir / "overlays").glob("*.mp4")) if (run_dir / "overlays").exists() else []
    if ov or vids:
        parts.append("<h2>Overlays (fitted model on every view)</h2>")
        if vids:
            parts.append("<p>Videos, one per camera: " + ", ".join(
                f'<a href="{html.escape(str(v.relative_to(run_dir)))}">{html.escape(v.stem)}</a>'
                for v in vids) + "</p>")
        if len(ov) > 12:
            parts.append("<p class=small>Every overlay: " + " ".join(
                f'<a href="{html.escape(str(p.relative_to(run_dir)))}">{html.escape(p.stem)}</a>'
                for p in ov) + "</p>")
        step = max(1, len(ov) // 12)
        for p in ov[::step][:12]:
            parts.append(f"<p class=small>frame {html.escape(p.stem)}</p>"
                         + _img(p, f"frame {p.stem}", jpeg=True))
    if tim:
        parts.append("<h2>Timing</h2>" + _table(
            ["what", "value"], [[html.escape(k), _timing_value(k, v)] for k, v in tim.items()]))
    if run:
        parts.append("<h2>Configuration</h2><pre>" + html.escape(
            json.dumps(run, indent=2, default=str)) + "</pre>")
    doc = (f"<!doctype html><html><head><meta charset=utf-8><title>{html.escape(title)}"
           f"</title><style>{_CSS}</style></head><body>{''.join(parts)}</body></html>")
    out = run_dir / "report.html"
    atomic_write_bytes(out, doc.encode("utf-8"))
    return out


def _reference_section(run_dir: Path) -> list[str]:
    """``reference.json`` (``swarmcap evaluate --reference/--reference-2d``) as tables."""
    p = run_dir / "reference.json"
    if not p.is_file():
        return []
    doc = read_json_file(p, "reference.json")
    if not isinstance(doc, dict):
        raise InputError(f"{p}: not a comparison written by swarmcap evaluate --reference")
    out: list[str] = []
    d3 = doc.get("3d")
    if isinstance(d3, dict) and isinstance(d3.get("per_joint"), dict):
        out.append("<h2>Against 3D keypoints of " + html.escape(Path(str(
            d3.get("reference", ""))).name) + "</h2>")
        out.append(f"<p>{len(d3.get('joints', []))} joints: mean <b>{_num(d3.get('mean_mm'))}"
                   f" mm</b>; worst frame {_num(d3.get('worst_frame_mm'))} mm; frames over "
                   f"100 mm: {d3.get('frames_over_100mm')}</p>")
        out.append(_table(["joint", "mean [mm]", "median [mm]", "p95 [mm]", "max [mm]"],
                          [[html.escape(str(k))] + [_num(v.get(c)) for c in
                           ("mean_mm", "median_mm", "p95_mm", "max_mm")]
                           for k, v in d3["per_joint"].items() if isinstance(v, dict)]))
    d2 = doc.get("2d")
    if isinstance(d2, dict) and isinstance(d2.get("cameras"), dict):
        out.append("<h2>Against 2D detections (confidence &gt; "
                   f"{html.escape(str(d2.get('threshold')))}, {html.escape(str(d2.get('model')))}"
                   ")</h2>")
        out.append(_table(["camera", "median [px]", "mean [px]", "detections"],
                          [[html.escape(str(k)), _num(v.get("median_px")),
                            _num(v.get("mean_px")), html.escape(str(v.get("n")))]
                           for k, v in d2["cameras"].items() if isinstance(v, dict)]))
    return out


def _tracking_section(run_dir: Path, run: dict[str, Any]) -> list[str]:
    """Passes on rebuilt plates, the body used, and the frames where the person was lost."""
    import csv

    out: list[str] = []
    bg = run.get("background")
    if isinstance(bg, dict):
        out.append("<h2>Background</h2><p>" + html.escape(str(bg.get("method", ""))) + "</p>")
        passes = bg.get("passes")
        if isinstance(passes, list):
            final = bg.get("final_pass")
            out.append(_table(["pass", "background", "pose change [mm]", "mean fitness",
                               "kept"],
                              [[html.escape(str(q.get("pass"))),
                                html.escape(str(q.get("background"))),
                                _num(q.get("change_mm")), _num(q.get("mean_fitness"), 4),
                                "yes" if q.get("pass") == final else ""] for q in passes
                               if isinstance(q, dict)]))
    refined = run.get("cameras_refined")
    if isinstance(refined, dict) and isinstance(refined.get("cameras"), dict):
        if "file" not in refined:
            where = "; no camera moved, the calibration is used as given"
        else:
            where = "; written to " + html.escape(str(refined["file"]))
            if not refined.get("used_by_result", True):
                where += "; not the run's calibration: the kept pass was tracked before it"
        out.append("<h2>Calibration refined from the silhouettes</h2><p>"
                   + html.escape(str(refined.get("method", ""))) + where + "</p>")
        out.append(_table(["camera", "shift du, dv [px]", "frames agreeing", "IoU before",
                           "IoU after", "applied"],
                          [[html.escape(str(k)),
                            html.escape(", ".join(f"{float(x):+.1f}"
                                                  for x in v.get("shift_px", []))),
                            _num(v.get("agree"), 2), _num(v.get("iou_before"), 3),
                            _num(v.get("iou_after"), 3), "yes" if v.get("applied") else "no"]
                           for k, v in refined["cameras"].items() if isinstance(v, dict)]))
    body = run.get("body")
    if isinstance(body, dict):
        over = body.get("overrides", {})
        out.append("<h2>Body</h2><p>stature " + _num(body.get("height"), 3) + " m"
                   + (" · " + ", ".join(f"{html.escape(str(k))} {_num(v, 3)} m"
                                        for k, v in over.items()) if isinstance(over, dict)
                      and over else "") + "</p>")
    fc = run_dir / "fitness.csv"
    if fc.is_file():
        try:
            rows = list(csv.DictReader(fc.read_text(encoding="utf-8").splitlines()))
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            raise InputError(f"{fc}: not readable ({exc})") from None
        lost = [r.get("frame", "?") for r in rows if r.get("lost") in ("1", "1.0")]
        rec = [r.get("frame", "?") for r in rows if r.get("recovered") in ("1", "1.0")]
        out.append("<h2>Lost person</h2><p>" + (
            f"lost in {len(lost)} frame(s): {html.escape(', '.join(lost[:40]))}; re-initialised "
            f"from the visual hull in {len(rec)}: {html.escape(', '.join(rec[:40]))}"
            if lost else "never lost (no fitness collapse, never floating)") + "</p>")
    return out


def _img(path: Path, alt: str, jpeg: bool = False) -> str:
    """An ``<img>`` with the picture embedded (base64), so the report stands alone."""
    import base64

    data = path.read_bytes()
    mime = "image/png"
    if jpeg:  # overlay mosaics: a JPEG is a tenth of the PNG
        import cv2
        import numpy as np

        img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
        if img is not None:
            ok, enc = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 85])
            if ok:
                data, mime = enc.tobytes(), "image/jpeg"
    b64 = base64.b64encode(data).decode("ascii")
    return f'<img src="data:{mime};base64,{b64}" alt="{html.escape(alt)}">'


def _timing_value(key: str, value: Any) -> str:
    if key == "frames" or key == "passes":
        return html.escape(str(int(float(value))))
    if key.endswith("_per_frame") or key == "s_per_frame":
        return _num(value, 3) + " s/frame"
    return _num(value, 3) + " s"


def _run_plots(run_dir: Path, run: dict[str, Any]) -> None:
    """Plots every run gets, truth or not: the pelvis path (top view), joint angles and the
    fitness against time (lost and recovered frames marked), silhouette agreement per camera."""
    import csv

    import numpy as np

    from swarmcap.body import DOF, PELVIS_XY
    from swarmcap.io.poses import read_poses_csv
    from swarmcap.report.plots import plot_series, plot_trajectory

    pc = run_dir / "poses.csv"
    if not pc.is_file():
        return
    frames, poses, _, _ = read_poses_csv(pc)
    fps = float(run.get("capture", {}).get("fps", 24.0) or 24.0)
    t = np.asarray(frames, np.float64) / fps
    plots = run_dir / "plots"
    plot_trajectory(poses[:, PELVIS_XY], plots / "pelvis_top_view.png", fps)
    deg = np.rad2deg
    plot_series(t, {n: deg(poses[:, DOF[f"{n}_flexion"]]) for n in
                    ("hip_l", "hip_r", "knee_l", "knee_r")}, plots / "angles_legs.png",
                "angle [deg]", "Hip and knee flexion")
    plot_series(t, {n: deg(poses[:, DOF[d]]) for n, d in
                    (("shoulder_l flexion", "shoulder_l_flexion"),
                     ("shoulder_r flexion", "shoulder_r_flexion"),
                     ("shoulder_l abduction", "shoulder_l_abduction"),
                     ("shoulder_r abduction", "shoulder_r_abduction"),
                     ("elbow_l", "elbow_l_flexion"), ("elbow_r", "elbow_r_flexion"))},
                plots / "angles_arms.png", "angle [deg]", "Shoulders and elbows")
    fc = run_dir / "fitness.csv"
    if not fc.is_file():
        return
    try:
        rows = list(csv.DictReader(fc.read_text(encoding="utf-8").splitlines()))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{fc}: not readable ({exc})") from None

    def col(name: str) -> np.ndarray:
        return np.array([float(r[name]) if r.get(name) not in (None, "") else np.nan
                         for r in rows])

    if not rows or "fitness_final" not in rows[0]:
        return
    tf = col("frame") / fps
    marks = {}
    if "lost" in rows[0]:
        marks["lost"] = tf[col("lost") > 0]
        marks["re-initialised"] = tf[col("recovered") > 0]
    if "limbs_recovered" in rows[0]:
        marks["limb searched again"] = tf[col("limbs_recovered") > 0]
    plot_series(tf, {"fitness": col("fitness_final")}, plots / "fitness.png", "fitness",
                "Fitness of the tracked pose", marks)
    ious = {k[4:]: col(k) for k in rows[0] if k.startswith("iou_")}
    if ious:
        plot_series(tf, ious, plots / "silhouette_agreement.png", "IoU",
                    "Silhouette agreement per camera (projected body vs foreground)")
