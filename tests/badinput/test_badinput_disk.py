"""Disk faults through the installed ``swarmcap`` command: read-only and full file systems.

Each case mounts a small private tmpfs in a new mount namespace (``unshare -rm``: no root
needed where user namespaces are allowed; skipped where they are not), runs one command there
and checks: exit 2, one error line naming the path and the reason, no traceback, and the file
system left as it was before the command (a folder output is whole or absent: the staging
folder of a command that ran out of space is removed).
"""

from __future__ import annotations

import shlex
import subprocess
from pathlib import Path

import pytest

from .conftest import can_mount, swarmcap_command

pytestmark = pytest.mark.skipif(not can_mount(), reason="cannot mount a private tmpfs here "
                                "(needs root or unprivileged user namespaces)")


def run_on_tmpfs(tmp: Path, options: str, args: list[str], fill: bool = False,
                 ) -> tuple[int, str, str, list[str]]:
    """Run ``swarmcap ARGS`` with a tmpfs mounted (``options``) at ``tmp/disk``.

    ``{disk}`` in ``args`` stands for the mount point. Returns (exit code, stdout, stderr,
    names left in the mount point).
    """
    disk = tmp / "disk"
    disk.mkdir()
    cmd = " ".join(shlex.quote(a.replace("{disk}", str(disk))) for a in [swarmcap_command(),
                                                                           *args])
    fill_cmd = (f"dd if=/dev/zero of={disk}/fill bs=4096 2>/dev/null; "
                if fill else "")
    script = (f"mount -t tmpfs -o {options} tmpfs {disk} || exit 99\n"
              f"{fill_cmd}"
              f"ls -A {disk} > {tmp}/before.txt\n"
              f"{cmd} > {tmp}/stdout.txt 2> {tmp}/stderr.txt; echo $? > {tmp}/rc.txt\n"
              f"ls -A {disk} > {tmp}/after.txt\n")
    p = subprocess.run(["unshare", "-rm", "sh", "-c", script], capture_output=True, text=True,
                       timeout=300, env={"PATH": "/usr/bin:/bin", "OPENBLAS_NUM_THREADS": "1",
                                         "HOME": str(tmp), "COLUMNS": "200"})
    assert p.returncode == 0, p.stderr
    before = (tmp / "before.txt").read_text().split()
    after = (tmp / "after.txt").read_text().split()
    assert after == before, f"left behind on the disk: {sorted(set(after) - set(before))}"
    return (int((tmp / "rc.txt").read_text()), (tmp / "stdout.txt").read_text(),
            (tmp / "stderr.txt").read_text(), after)


def _check(rc: int, err: str, *words: str) -> None:
    assert "Traceback" not in err, err
    assert rc == 2, err
    lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1, err
    for w in words:
        assert w.lower() in lines[0].lower(), (w, err)


SYNTH = ["synth", "--rig", "ring-3", "--size", "160x120", "--no-progress"]


def test_synth_read_only(tmp_path: Path) -> None:
    rc, _, err, _ = run_on_tmpfs(tmp_path, "ro,size=1m", [*SYNTH, "--frames", "2", "--out",
                                                          "{disk}/cap"])
    _check(rc, err, "{}/cap".format(tmp_path / "disk"), "read-only")


def test_track_read_only(tmp_path: Path, tiny_capture: Path) -> None:
    rc, _, err, _ = run_on_tmpfs(tmp_path, "ro,size=1m", [
        "track", str(tiny_capture), "--particles", "6", "--iterations", "1", "--no-progress",
        "--out", "{disk}/run"])
    _check(rc, err, "--out", "read-only")


def test_synth_disk_full_before(tmp_path: Path) -> None:
    rc, _, err, _ = run_on_tmpfs(tmp_path, "size=256k", [*SYNTH, "--frames", "2", "--out",
                                                         "{disk}/cap"], fill=True)
    _check(rc, err, "no space left")


def test_synth_disk_full_during(tmp_path: Path) -> None:
    """The test file fits, the capture (about 3.4 MB) does not: no half-made capture stays."""
    rc, _, err, after = run_on_tmpfs(tmp_path, "size=1m", [*SYNTH, "--frames", "20", "--out",
                                                           "{disk}/cap"])
    _check(rc, err, "no space left", str(tmp_path / "disk"))  # the file that did not fit
    assert after == []


def test_cues_disk_full_during(tmp_path: Path, tiny_capture: Path) -> None:
    rc, _, err, after = run_on_tmpfs(tmp_path, "size=128k", [
        "cues", str(tiny_capture), "--no-progress", "--out", "{disk}/cues"])
    _check(rc, err, "no space left", str(tmp_path / "disk"))
    assert after == []


def test_evaluate_json_read_only(tmp_path: Path, tiny_run: Path) -> None:
    rc, _, err, _ = run_on_tmpfs(tmp_path, "ro,size=64k", [
        "evaluate", str(tiny_run), "--json", "{disk}/e.json"])
    _check(rc, err, "--json", "read-only")
