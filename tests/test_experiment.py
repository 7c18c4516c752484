"""``swarmcap experiment paper`` and ``swarmcap batch``: a reduced grid on two tiny synthetic
captures, the same tables in-process and on a Dask LocalCluster, resume without recomputing,
a worker killed mid-run, and a batch over a folder of captures."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
from pathlib import Path

import pytest

from conftest import swarmcap_cli
from swarmcap.commands.experiment import spread_multi_values

GRID = ["--seeds", "2", "--particles", "20", "30", "--iterations", "3", "--methods", "pso",
        "glpso"]


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    p = swarmcap_cli(*args)
    assert p.returncode == 0, p.stdout + p.stderr
    return p


@pytest.fixture(scope="module")
def captures(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    root = tmp_path_factory.mktemp("caps")
    caps = [root / "walk_a", root / "walk_b"]
    for seed, c in enumerate(caps, start=1):
        _cli("synth", "--frames", "4", "--size", "160x90", "--seed", str(seed), "--out", str(c))
    return caps


@pytest.fixture(scope="module")
def local_run(captures: list[Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("exp") / "local"
    _cli("experiment", "paper", "--captures", *map(str, captures), *GRID,
         "--scheduler", "local", "--out", str(out))
    return out


def _results(out: Path) -> dict[str, dict[str, object]]:
    return {str(p.relative_to(out)): json.loads(p.read_text())
            for p in sorted((out / "runs").rglob("result.json"))}


def test_several_values_after_one_flag() -> None:
    argv = ["experiment", "paper", "--captures", "A", "B", "--seeds", "2", "--particles", "1",
            "2", "--out", "D"]
    assert spread_multi_values(argv) == [
        "experiment", "paper", "--captures", "A", "--captures", "B", "--seeds", "2",
        "--particles", "1", "--particles", "2", "--out", "D"]
    assert spread_multi_values(["track", "A", "B"]) == ["track", "A", "B"]


@pytest.mark.slow
def test_grid_writes_the_tables_and_resumes(local_run: Path, captures: list[Path]) -> None:
    tables = local_run / "tables"
    for name in ("table1.csv", "table1.md", "table2.csv", "table2.md", "table3.csv",
                 "table3.md", "fig5.png"):
        assert (tables / name).is_file(), name
    rows = list(csv.DictReader((tables / "table1.csv").open()))
    assert len(rows) == 2 * 2 * 2  # captures × methods × budgets
    assert all(r["seeds"] == "2" and float(r["mean_error_mm"]) > 0 for r in rows)
    t2 = list(csv.DictReader((tables / "table2.csv").open()))
    assert {r["marker"] for r in t2} == {"RKNE", "RTIB"}
    t3 = list(csv.DictReader((tables / "table3.csv").open()))
    assert {r["threads"] for r in t3} == {"1"}
    res = _results(local_run)
    assert len(res) == 16
    assert "runs/walk_a/glpso-30x3/seed1/result.json" in res
    stamps = {p: p.stat().st_mtime_ns for p in (local_run / "runs").rglob("result.json")}
    p = _cli("experiment", "paper", "--captures", *map(str, captures), *GRID,
             "--scheduler", "local", "--out", str(local_run))
    assert "16 runs, 16 already done" in p.stderr
    assert {q: q.stat().st_mtime_ns for q in stamps} == stamps  # nothing recomputed


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_tables(local_run: Path, captures: list[Path],
                                                  tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    out = tmp_path / "dask"
    _cli("experiment", "paper", "--captures", *map(str, captures), *GRID,
         "--scheduler", "dask-local:2", "--out", str(out))
    for t in ("table1.csv", "table2.csv"):
        assert (out / "tables" / t).read_text() == (local_run / "tables" / t).read_text()
    a, b = _results(local_run), _results(out)
    assert {k: v["poses_sha256"] for k, v in a.items()} == \
        {k: v["poses_sha256"] for k, v in b.items()}  # bit-identical poses


@pytest.mark.slow
def test_a_killed_worker_loses_nothing(local_run: Path, captures: list[Path],
                                       tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    from distributed import Client, LocalCluster

    from swarmcap.evaluate.experiment import grid, run_experiment

    out = tmp_path / "killed"
    specs = grid(captures, out, seeds=2, particles=[20, 30], iterations=[3])
    killed: list[int] = []
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:

        def kill_one(_: dict[str, object]) -> None:
            if not killed:
                pids = client.run(os.getpid)
                killed.append(next(iter(pids.values())))
                os.kill(killed[0], signal.SIGKILL)

        rows = run_experiment(specs, out, client, on_result=kill_one)
    assert killed and len(rows) == 16
    a, b = _results(local_run), _results(out)
    assert {k: v["poses_sha256"] for k, v in a.items()} == \
        {k: v["poses_sha256"] for k, v in b.items()}
    assert (out / "tables" / "table1.csv").read_text() == \
        (local_run / "tables" / "table1.csv").read_text()


@pytest.mark.slow
def test_batch_tracks_every_capture_and_resumes(captures: list[Path], tmp_path: Path) -> None:
    session = tmp_path / "session"
    session.mkdir()
    for c in captures:
        (session / c.name).symlink_to(c)
    (session / "notes").mkdir()  # not a trial: left out
    out = tmp_path / "batch"
    args = ("batch", str(session), "--out", str(out), "--particles", "20", "--iterations", "3",
            "--overlay-every", "0", "--scheduler", "local")
    _cli(*args)
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["trial"] for r in rows] == ["walk_a", "walk_b"]
    assert all(r["frames"] == "4" and float(r["mean_error_mm"]) > 0 for r in rows)
    assert (out / "summary.md").is_file() and (out / "walk_a" / "poses.csv").is_file()
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("*/batch.json")}
    assert len(stamps) == 2
    _cli(*args)
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps


def test_batch_finds_the_trials_of_a_pose2sim_session(captures: list[Path],
                                                      tmp_path: Path) -> None:
    """Session/calibration/Calib_scene.toml + Session/<trial>/images/<cam>/: the trials are
    found, the calibration folder and a folder of notes are not trials."""
    from swarmcap.batch.session import find_trials

    session = tmp_path / "Session"
    (session / "calibration").mkdir(parents=True)
    (session / "calibration" / "Calib_scene.toml").write_text(
        (captures[0] / "calibration.toml").read_text())
    for i, c in enumerate(captures, start=1):
        (session / f"trial_{i}").mkdir()
        (session / f"trial_{i}" / "images").symlink_to(c / "images")
    (session / "notes").mkdir()
    assert [t.name for t in find_trials(session)] == ["trial_1", "trial_2"]


@pytest.mark.slow
def test_timing_runs_with_other_thread_counts(captures: list[Path], tmp_path: Path) -> None:
    """``--threads 1 2``: the grid with 1 thread, one timing run per setting with 2 (Table 3);
    Tables 1-2 come from the 1-thread runs only."""
    out = tmp_path / "threads"
    _cli("experiment", "paper", "--captures", str(captures[0]), "--seeds", "1", "--particles",
         "20", "--iterations", "3", "--methods", "pso", "--threads", "1", "2", "--out", str(out))
    assert (out / "runs" / "walk_a" / "pso-20x3-t2" / "seed0" / "result.json").is_file()
    t3 = list(csv.DictReader((out / "tables" / "table3.csv").open()))
    assert sorted(r["threads"] for r in t3) == ["1", "2"]
    t1 = list(csv.DictReader((out / "tables" / "table1.csv").open()))
    assert [r["seeds"] for r in t1] == ["1"]


@pytest.mark.slow
def test_batch_on_a_scheduler_address(captures: list[Path], tmp_path: Path) -> None:
    """``--scheduler tcp://...``: the batch runs on a cluster someone else started."""
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    session = tmp_path / "session"
    session.mkdir()
    for c in captures:
        (session / c.name).symlink_to(c)
    out = tmp_path / "batch"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        _cli("batch", str(session), "--out", str(out), "--particles", "20", "--iterations",
             "3", "--overlay-every", "0", "--scheduler", cluster.scheduler_address)
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["trial"] for r in rows] == ["walk_a", "walk_b"]
