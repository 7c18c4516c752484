"""The report opened in headless Chromium: no console errors, every image loaded, also when
``report.html`` alone is copied to another folder (the pictures are embedded)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from swarmcap.cli import main

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def chromium() -> str:
    """Debian's chromium, installed when absent (skip where that cannot be done)."""
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    if shutil.which("apt-get") is None:
        pytest.skip("no chromium and no apt-get to install it")
    try:
        subprocess.run(["apt-get", "update", "-qq"], capture_output=True, timeout=300,
                       check=True)
        subprocess.run(["apt-get", "install", "-y", "-qq", "chromium"], capture_output=True,
                       timeout=900, check=True)
    except (subprocess.SubprocessError, OSError) as exc:
        pytest.skip(f"chromium could not be installed here ({type(exc).__name__})")
    found = shutil.which("chromium")
    if found is None:
        pytest.skip("chromium could not be installed here")
    return found


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("rep")
    assert main(["synth", "--rig", "ring-3", "--size", "160x120", "--frames", "4",
                 "--no-progress", "--out", str(root / "cap")]) == 0
    run = root / "run"
    assert main(["track", str(root / "cap"), "--particles", "20", "--iterations", "2",
                 "--overlay-every", "1", "--no-progress", "--out", str(run)]) == 0
    assert (run / "report.html").is_file()
    return run / "report.html"


def _open(browser: str, page: Path, profile: Path) -> tuple[str, list[str]]:
    """Title set by a check script (count of images, all loaded?) and console messages."""
    probe = page.with_name(page.stem + "_probe.html")
    html = page.read_text(encoding="utf-8")
    probe.write_text(html.replace("</body>", "<script>document.title=document.images.length+"
                                  "':'+([...document.images].every(i=>i.complete&&"
                                  "i.naturalWidth>0)?'ALL-OK':'BROKEN')</script></body>"),
                     encoding="utf-8")
    p = subprocess.run([browser, *FLAGS, f"--user-data-dir={profile}", "--enable-logging=stderr",
                        "--v=0", "--virtual-time-budget=5000", "--dump-dom", probe.as_uri()],
                       capture_output=True, text=True, timeout=120)
    title = p.stdout.split("<title>")[1].split("</title>")[0] if "<title>" in p.stdout else ""
    console = [ln for ln in p.stderr.splitlines() if "CONSOLE" in ln]
    return title, console


def test_report_in_chromium(report: Path, tmp_path: Path) -> None:
    browser = chromium()
    title, console = _open(browser, report, tmp_path / "profile")
    n, state = title.split(":")
    assert int(n) >= 4 and state == "ALL-OK", title
    assert console == [], console
    alone = tmp_path / "elsewhere" / "report.html"
    alone.parent.mkdir()
    shutil.copy(report, alone)
    title2, console2 = _open(browser, alone, tmp_path / "profile2")
    assert title2 == title and console2 == [], (title2, console2)
