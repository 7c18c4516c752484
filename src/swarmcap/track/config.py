"""Tracker configuration: one frozen dataclass tree, loaded once from CLI options or TOML."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from swarmcap.errors import InputError
from swarmcap.optim import APFConfig, GLPSOConfig, SigmaConfig, paper_budgets

METHODS = ("glpso", "pso", "apf")


@dataclass(frozen=True)
class TrackerConfig:
    """Everything that decides a tracking run's result (with the capture and the seed).

    Attributes
    ----------
    method : {"glpso", "pso", "apf"}
    particles : int
        PSO swarm size; for GLPSO the total of the paper's split (100 → 60+20+20,
        200 → 100+50+50, 300 → 200+50+50) unless the three budgets are given; for APF the
        number of particles is chosen so that particles × layers = particles × iterations.
    iterations : int
        PSO iterations per stage (each iteration is one evaluation of the swarm).
    global_particles, legs_particles, arms_particles : int, optional
        Free GLPSO budgets.
    apf_layers : int
        APF annealing layers.
    seed : int
        The one seed of the run's ``numpy.random.Generator``.
    threads : int, optional
        numba threads for the fitness engine (results do not depend on it).
    overlay_every : int
        Write an overlay of every Nth frame (0 = none).
    checkpoint_every : int
        Save a resumable checkpoint every N frames.
    start, stop : int, optional
        Frame range (stop exclusive).
    glpso : GLPSOConfig
        Accept rule, seeding and swarm settings (its ``pso``) shared by PSO and GLPSO.
    init_refine : bool
        Refine the given initial pose on frame 0 with a GLPSO step (the paper starts from a
        given pose; refining it guards against a slightly wrong initial pose).
    """

    method: str = "glpso"
    particles: int = 300
    iterations: int = 20
    global_particles: int | None = None
    legs_particles: int | None = None
    arms_particles: int | None = None
    apf_layers: int = 5
    seed: int = 0
    threads: int | None = None
    overlay_every: int = 10
    checkpoint_every: int = 10
    start: int = 0
    stop: int | None = None
    init_refine: bool = True
    glpso: GLPSOConfig = field(default_factory=GLPSOConfig)
    apf: APFConfig = field(default_factory=APFConfig)
    sigma: SigmaConfig = field(default_factory=SigmaConfig)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise InputError(f"tracker method must be one of {METHODS}, got {self.method!r}")
        if self.particles < 3:
            raise InputError(f"--particles must be at least 3, got {self.particles}")
        if self.iterations < 1:
            raise InputError(f"--iterations must be at least 1, got {self.iterations}")
        if self.apf_layers < 1:
            raise InputError(f"--apf-layers must be at least 1, got {self.apf_layers}")

    def budgets(self) -> tuple[int, int, int]:
        """GLPSO (global, legs, arms) particle counts."""
        given = (self.global_particles, self.legs_particles, self.arms_particles)
        if all(v is None for v in given):
            return paper_budgets(self.particles)
        base = paper_budgets(self.particles)
        out = tuple(int(v) if v is not None else b for v, b in zip(given, base, strict=True))
        if out[0] < 2:
            raise InputError(f"--global-particles must be at least 2, got {out[0]}")
        return out  # type: ignore[return-value]

    def label(self) -> str:
        """Short name such as ``glpso-300x20``."""
        return f"{self.method}-{self.particles}x{self.iterations}"

    def to_dict(self) -> dict[str, Any]:
        d = {k: v for k, v in asdict(self).items() if v is not None
             and k not in ("glpso", "apf", "sigma")}
        d["glpso"] = self.glpso.to_dict()
        d["apf"] = self.apf.to_dict()
        d["sigma"] = self.sigma.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TrackerConfig:
        d = dict(d)
        sub: dict[str, Any] = {}
        for key, kind in (("glpso", GLPSOConfig), ("apf", APFConfig),
                          ("sigma", SigmaConfig)):
            if key in d:
                sub[key] = kind.from_dict(d.pop(key))
        known = {f for f in cls.__dataclass_fields__}
        unknown = set(d) - known
        if unknown:
            raise InputError(f"unknown tracker settings {sorted(unknown)}")
        return replace(cls(), **d, **sub)
