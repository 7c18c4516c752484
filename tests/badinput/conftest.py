"""Fixtures of the bad-input suite: the installed ``swarmcap`` command, run in a subprocess.

Every case runs the real entry point (the console script pip installed), as a user would, and
checks what a user sees: the exit code, one error line that names what is wrong, no traceback,
and that the output location is exactly as it was before (nothing created, changed or left
half-made).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"


def swarmcap_command() -> str:
    """The console script installed next to this Python (``pip install -e .``)."""
    exe = Path(sys.executable).parent / "swarmcap"
    if exe.is_file():
        return str(exe)
    found = shutil.which("swarmcap")
    if found is None:  # pragma: no cover - the README's install step makes it
        pytest.fail("the swarmcap command is not installed (pip install -e .)")
    return found


@dataclass(frozen=True)
class Result:
    rc: int
    out: str
    err: str

    @property
    def text(self) -> str:
        return self.out + self.err

    def error_lines(self) -> list[str]:
        return [ln for ln in self.err.splitlines() if ln.lower().startswith("error:")]


def run_cli(args: list[str], cwd: Path | None = None, timeout: float = 120,
            env: dict[str, str] | None = None) -> Result:
    e = dict(os.environ)
    e.setdefault("OPENBLAS_NUM_THREADS", "1")
    e["COLUMNS"] = "200"  # messages on one line, whatever the terminal
    e.update(env or {})
    p = subprocess.run([swarmcap_command(), *args], cwd=cwd, capture_output=True, text=True,
                       timeout=timeout, env=e, stdin=subprocess.DEVNULL)
    return Result(p.returncode, p.stdout, p.stderr)


def snapshot(path: Path) -> object:
    """What is at ``path`` (recursively: names, sizes, contents' mtimes), to compare later."""
    if not path.exists() and not path.is_symlink():
        return None
    if path.is_file():
        st = path.stat()
        return ("file", st.st_size, st.st_mtime_ns)
    return ("dir", {p.relative_to(path).as_posix(): (p.is_dir(), p.stat().st_size if p.is_file()
                                                     else 0, p.stat().st_mtime_ns)
                    for p in sorted(path.rglob("*"))})


def leftovers(parent: Path) -> list[str]:
    """Staging folders or temp files a failed command must not leave behind."""
    if not parent.is_dir():
        return []
    return sorted(p.name for p in parent.iterdir()
                  if ".partial-" in p.name or ".old-" in p.name or p.name.endswith(".tmp")
                  or p.name.startswith(".swarmcap-write-test"))


@pytest.fixture(scope="session")
def tiny_capture(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 3-frame, 3-camera 96×64 synthetic capture made by ``swarmcap synth``."""
    out = tmp_path_factory.mktemp("bi") / "capture"
    r = run_cli(["synth", "--rig", "ring-3", "--size", "96x64", "--frames", "3", "--seed", "2",
                 "--no-progress", "--out", str(out)])
    assert r.rc == 0, r.text
    return out


@pytest.fixture(scope="session")
def tiny_run(tiny_capture: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run of ``swarmcap track`` on :func:`tiny_capture` (6 particles, 1 iteration)."""
    out = tmp_path_factory.mktemp("bi") / "run"
    r = run_cli(["track", str(tiny_capture), "--particles", "6", "--iterations", "1",
                 "--no-progress", "--overlay-every", "0", "--out", str(out)])
    assert r.rc == 0, r.text
    return out


def can_mount() -> bool:
    """Whether a private tmpfs can be mounted (root, or a user namespace) for disk faults."""
    if shutil.which("unshare") is None:
        return False
    try:
        p = subprocess.run(["unshare", "-rm", "sh", "-c",
                            "d=$(mktemp -d) && mount -t tmpfs -o size=64k tmpfs $d && umount $d"],
                           capture_output=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return p.returncode == 0
