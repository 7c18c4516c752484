"""Tests of the optimiser configs (swarmcap.optim.config): TOML round trip and validation."""

from __future__ import annotations

import tomllib

import pytest

from swarmcap.errors import InputError
from swarmcap.optim import APFConfig, GLPSOConfig, PSOConfig, SigmaConfig


@pytest.mark.parametrize(
    "cfg",
    [
        PSOConfig(),
        PSOConfig(coefficients="inertia", c1=1.5, topology="ring", ring_k=2, bounds="clamp"),
        SigmaConfig(knee_deg=12.0, scale=1.5),
        GLPSOConfig(),
        GLPSOConfig(accept_if_not_worse=False, pso=PSOConfig(coefficients="inertia")),
        APFConfig(survival=0.4, schedule="parsec"),
    ],
)
def test_dict_and_toml_round_trip(cfg: object) -> None:
    tomli_w = pytest.importorskip("tomli_w")
    d = cfg.to_dict()  # type: ignore[attr-defined]
    assert None not in d.values()
    assert type(cfg).from_dict(d) == cfg  # type: ignore[attr-defined]
    text = tomli_w.dumps(d)
    assert type(cfg).from_dict(tomllib.loads(text)) == cfg  # type: ignore[attr-defined]


def test_from_dict_errors() -> None:
    with pytest.raises(InputError, match="unknown"):
        PSOConfig.from_dict({"chii": 0.7})
    with pytest.raises(InputError, match="topology"):
        PSOConfig.from_dict({"topology": "star"})
    with pytest.raises(InputError, match="did you mean 'accept_if_not_worse'"):
        GLPSOConfig.from_dict({"accept_if_not_worse_": True})
    with pytest.raises(InputError, match="expected true or false"):
        GLPSOConfig.from_dict({"accept_if_not_worse": 1})
    with pytest.raises(InputError, match="expected a table"):
        GLPSOConfig.from_dict({"pso": 5})
    with pytest.raises(InputError, match="expected a number, got 'x'"):
        PSOConfig.from_dict({"chi": "x"})
    with pytest.raises(InputError):
        SigmaConfig.from_dict({"knee_deg": -1.0})
    assert GLPSOConfig.from_dict({"pso": {"bounds": "clamp"}}).pso.bounds == "clamp"
    assert GLPSOConfig.from_dict(None) == GLPSOConfig()
