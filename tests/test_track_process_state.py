"""Importing swarmcap changes no process state; thread settings are scoped."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numba
import pytest

from swarmcap.threads import numba_threads

_PROBE = """
import json, os, sys
import numba
env0, threads0 = dict(os.environ), numba.get_num_threads()
import swarmcap, swarmcap.track, swarmcap.optim, swarmcap.cli  # noqa: E401
changed = sorted(k for k in set(env0) | set(os.environ) if env0.get(k) != os.environ.get(k))
print(json.dumps({"env": changed, "threads": [threads0, numba.get_num_threads()]}))
"""


def _probe(env: dict[str, str]) -> dict[str, list[object]]:
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                         text=True, check=True, timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def test_import_leaves_environment_and_numba_threads_alone() -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("GOMP_SPINCOUNT",
                                                             "OMP_WAIT_POLICY")}
    got = _probe(env)
    assert got["env"] == []
    assert got["threads"][0] == got["threads"][1]


def test_tune_openmp_is_explicit_and_yields_to_the_user() -> None:
    import swarmcap

    mp = pytest.MonkeyPatch()
    try:
        mp.delenv("GOMP_SPINCOUNT", raising=False)
        mp.delenv("OMP_WAIT_POLICY", raising=False)
        assert swarmcap.tune_openmp() is True
        assert os.environ["GOMP_SPINCOUNT"] == swarmcap.GOMP_SPINCOUNT
        assert swarmcap.tune_openmp() is False  # already set: left as it is
        mp.delenv("GOMP_SPINCOUNT")
        mp.setenv("OMP_WAIT_POLICY", "passive")
        assert swarmcap.tune_openmp() is False
        assert "GOMP_SPINCOUNT" not in os.environ
    finally:
        mp.undo()


def test_numba_threads_restores_the_previous_count() -> None:
    before = numba.get_num_threads()
    with numba_threads(1) as n:
        assert n == 1 == numba.get_num_threads()
    assert numba.get_num_threads() == before
    with numba_threads(None) as n:
        assert n == before
    try:
        with numba_threads(1):
            raise RuntimeError("inside")
    except RuntimeError:
        pass
    assert numba.get_num_threads() == before


def test_a_swallowed_interrupt_is_raised_between_frames() -> None:
    """An interrupt noted by the CLI's handler but swallowed on its way (raised inside a ctypes
    callback while numba compiles) is raised by the next check, once."""
    import pytest

    from swarmcap import interrupts

    interrupts.clear()
    interrupts.check()  # nothing noted: nothing raised
    interrupts.request()
    assert interrupts.pending()
    with pytest.raises(KeyboardInterrupt):
        interrupts.check()
    assert not interrupts.pending()
    interrupts.check()
