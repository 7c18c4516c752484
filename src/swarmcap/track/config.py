"""Tracker configuration: one frozen dataclass tree, loaded once from CLI options or TOML."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from swarmcap.config import NONNEG, check_range
from swarmcap.config import DictMixin as _DictMixin
from swarmcap.errors import InputError
from swarmcap.io.runfiles import TomlTable
from swarmcap.optim import APFConfig, GLPSOConfig, SigmaConfig, paper_budgets

if TYPE_CHECKING:
    from swarmcap.cues import CueConfig
    from swarmcap.fitness import FitnessConfig
    from swarmcap.optim.frame import OptimiserSpec

METHODS = ("glpso", "pso", "apf")
BACKGROUND_CHOICES = ("fitness", "last")

OptionValue = int | float | str | bool | None
"""A command-line option's value (None: not given)."""


@dataclass(frozen=True)
class TrackerConfig(_DictMixin):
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
    work_scale : float
        Resolution the tracker works at, as a share of the footage's (0 = automatic: halved
        until the larger image side is at most 1280 px, :mod:`swarmcap.io.scaled`).
    overlay_videos : bool
        With overlays (``overlay_every > 0``), also write ``overlays/<cam>.mp4``: every frame
        of every camera with the model drawn.
    floor_z : float
        Height [m] of the floor the subject stands on, in the calibration's world (z up):
        0 for a lab floor at the calibration's origin; a treadmill belt or a stage above it
        needs its height (the fitness's floor prior and the cast-shadow check use it).
    estimate_floor : bool
        With ``floor_z`` 0 (none stated) and no clean plate of the capture's own (segmented
        footage, rebuilt plates, ``--background-from``): estimate the height of what the
        subject stands on from the silhouettes' visual hull (:mod:`swarmcap.track.support`)
        and use it when it is 3 cm or more above 0 (a treadmill belt, a stage); ``run.toml``
        ``[floor]``.
    recover_lost : bool
        Detect a lost person (fitness collapse, or both feet high above the floor while the
        silhouettes reach it) and re-initialise from the visual hull
        (:mod:`swarmcap.track.lost`); marked in ``fitness.csv`` (``lost``, ``recovered``).
    estimate_body : bool
        When the capture does not state the subject's stature, search it in the passes
        (:func:`swarmcap.track.body_size.stature_by_tracking`); ``run.toml`` ``[body]``.
    learn_skin : bool
        Without ``initial_pose.toml``, learn the skin colour at the automatic initial pose
        (and count segments that are bare skin there in the skin term).  Off by default: on
        the Pose2Sim trial (a bare torso) the learned model marks 50-69 % of the forearms' and
        12-23 % of the torso's pixels as skin, and the forearm term then pulled the arms onto
        the chest (12-joint distance to Pose2Sim 93 mm against 57.5 mm with the generic model);
        counting a torso with 10 % skin as bare mends that (59 mm) but also marks two of five
        clothed synthetic subjects as bare.
    background_passes : int
        Without a clean plate: at most this many passes, each on plates rebuilt from the
        previous pass's poses (:mod:`swarmcap.track.passes`); 1 = the temporal median only.
        Default 4: the median's pass, one on widely excluded plates, two on narrowly excluded
        ones, of which ``background_choose`` keeps one.
    background_choose : str
        Which pass is the result: ``"fitness"`` (default) the pass on narrowly excluded plates
        (pass 3 or later) with the highest mean ``fitness_final`` over the frames, ``"last"``
        the last pass tracked.  Each pass starts afresh from its own automatic initial pose
        and a narrow plate keeps what its poses got wrong, so a later pass is another draw,
        not a refinement: always keeping pass 4 helped on Pose2Sim's balancing trial (worst
        joint 79 / 95 / 80 → 78 / 75 / 77 mm) and did harm on synthetic people moving on the
        spot without a plate (squat 33.1 → 43.5 mm, turn 51.3 → 87.2 mm), where the mean
        fitness keeps pass 3.
    refine_cameras : bool
        Without a clean plate: after pass 3 (the first on narrowly excluded plates), move
        each camera's principal point by the image shift that lays the tracked body best on
        its foreground in most frames (:mod:`swarmcap.track.camera_refine`); the passes
        after it use that calibration, and when one of them is kept it is the run's
        (``RUN/calibration.toml``, used by the overlays, ``swarmcap evaluate`` and
        ``report``; ``[cameras_refined]`` ``used_by_result``), else it is kept as
        ``passes/4/calibration.toml``.  With the person segmenter (one pass otherwise) the
        shifts are measured on its first pass's masks and, when one is applied, a second pass
        is tracked with them; the fitter of the two is kept
        (:func:`swarmcap.track.passes.track_segmented`).  On by default; it needs
        ``background_passes`` >= 4 on rebuilt plates (>= 2 with the segmenter), and a run
        with a clean plate keeps the calibration as it is.  On Pose2Sim's balancing trial it moves
        cam01 by (+8.6 to +10.3, -1) px and cam03 by (+8, +11 to +12) px, and the median 2D
        distance to OpenPose's detections falls from 23 / 25 to 17 / 16 px there; on
        synthetic captures with an exact calibration it moves nothing (under 1.2 px).
    background_tol_mm : float
        Stop the passes when the poses change by less than this [mm].
    save_masks : bool
        Write the foreground masks the tracker used (``RUN/masks/<cam>/NNNNNN.png``, at the
        working resolution).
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
    work_scale: float = 0.0
    save_masks: bool = False
    overlay_videos: bool = True
    floor_z: float = 0.0
    estimate_floor: bool = True
    recover_lost: bool = True
    estimate_body: bool = True
    learn_skin: bool = False
    background_passes: int = 4
    background_choose: str = "fitness"
    background_tol_mm: float = 10.0
    refine_cameras: bool = True
    glpso: GLPSOConfig = field(default_factory=GLPSOConfig)
    apf: APFConfig = field(default_factory=APFConfig)
    sigma: SigmaConfig = field(default_factory=SigmaConfig)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise InputError(f"method must be one of {', '.join(METHODS)}, "
                             f"got {self.method!r}")
        _at_least("particles", self.particles, 3, MAX_PARTICLES)
        _at_least("iterations", self.iterations, 1, MAX_ITERATIONS)
        _at_least("apf_layers", self.apf_layers, 1, MAX_ITERATIONS)
        for name in ("legs_particles", "arms_particles"):
            v = getattr(self, name)
            if v is not None:
                _at_least(name, v, 0, MAX_PARTICLES)
        if self.global_particles is not None:
            _at_least("global_particles", self.global_particles, 2, MAX_PARTICLES)
        _at_least("seed", self.seed, 0, 2**63 - 1)
        if self.threads is not None:
            _at_least("threads", self.threads, 1, 1024)
        _at_least("overlay_every", self.overlay_every, 0, 2**31)
        _at_least("checkpoint_every", self.checkpoint_every, 1, 2**31, option=None)
        _at_least("start", self.start, 0, 2**31, option="--frames")
        _at_least("background_passes", self.background_passes, 1, 10, option=None)
        if self.background_choose not in BACKGROUND_CHOICES:
            raise InputError(f"background_choose must be one of "
                             f"{', '.join(BACKGROUND_CHOICES)}, got {self.background_choose!r}")
        check_range("floor_z", self.floor_z, (-5.0, 5.0), option="--floor-z")
        check_range("background_tol_mm", self.background_tol_mm, NONNEG)
        if self.work_scale != 0.0:
            check_range("work_scale", self.work_scale, (1 / 16, 1.0), option="--work-scale")
        if self.stop is not None and self.stop <= self.start:
            raise InputError(f"--frames {self.start}:{self.stop}: the range is empty "
                             "(B must be larger than A)")

    def budgets(self) -> tuple[int, int, int]:
        """GLPSO (global, legs, arms) particle counts."""
        g, legs, arms = paper_budgets(self.particles)
        return (g if self.global_particles is None else int(self.global_particles),
                legs if self.legs_particles is None else int(self.legs_particles),
                arms if self.arms_particles is None else int(self.arms_particles))

    def label(self) -> str:
        """Short name such as ``glpso-300x20``."""
        return f"{self.method}-{self.particles}x{self.iterations}"

    def result_dict(self) -> dict[str, Any]:
        """The settings a run's poses depend on (what a resumed run must share).

        Leaves out ``threads`` (results do not depend on it), ``overlay_every``,
        ``checkpoint_every``, ``save_masks`` (outputs only) and ``stop`` (a resumed run may go
        further).
        """
        d = self.to_dict()
        for k in ("threads", "overlay_every", "checkpoint_every", "stop", "save_masks",
                  "overlay_videos"):
            d.pop(k, None)
        return d

    @classmethod
    def from_file(cls, path: Path) -> TrackerConfig:
        """The ``[tracker]`` table of a settings TOML (or the whole file when it has none):
        :meth:`RunConfig.from_file`'s tracker."""
        return RunConfig.from_file(path).tracker

    def with_options(self, **options: OptionValue) -> TrackerConfig:
        """A copy with the given options replaced; ``None`` means "not given", so only what
        the user typed overrides the file (``--frames`` gives ``start``/``stop`` together)."""
        given: dict[str, Any] = {k: v for k, v in options.items() if v is not None}
        if "stop" in options and "start" in given:
            given["stop"] = options["stop"]
        return replace(self, **given)


MAX_PARTICLES = 100_000
MAX_ITERATIONS = 10_000


def _at_least(key: str, value: OptionValue, lo: int, hi: int, option: str | None = "") -> None:
    """A whole-number setting in ``lo..hi``, named by its key and by the option that sets it
    (``""``: ``--key``; ``None``: none does)."""
    if option == "":
        option = "--" + key.replace("_", "-")
    check_range(key, value, (lo, hi), option=option, integer=True)


RUN_RECORD_TABLES = ("swarmcap", "capture", "seed", "timing", "versions", "body",
                     "body_estimate", "background", "floor", "cameras_refined")
"""Tables of ``run.toml`` that record a run rather than set it (ignored when a run.toml is
read as a configuration)."""

SETTINGS_TABLES = ("tracker", "cues", "fitness")


def _default_cues() -> CueConfig:
    from swarmcap.cues import CueConfig

    return CueConfig()


def _default_fitness() -> FitnessConfig:
    from swarmcap.fitness import FitnessConfig

    return FitnessConfig()


@dataclass(frozen=True)
class RunConfig:
    """Every setting of a run, one tree: what ``run.toml`` records whole and what a resumed
    run's checkpoint must share.

    Attributes
    ----------
    tracker : TrackerConfig
        The frame loop and the optimiser: ``method``, ``particles``, ``iterations``, the GLPSO
        budgets, ``apf_layers`` and the ``glpso``/``apf``/``sigma`` tables (``[tracker]`` of
        ``run.toml``; :meth:`optimiser` is the optimiser's share of it).
    cues : swarmcap.cues.CueConfig
        ``[cues]``.
    fitness : swarmcap.fitness.FitnessConfig
        ``[fitness]``.

    Notes
    -----
    ``tracker.floor_z`` is the one source of the floor height: :meth:`of` copies a non-zero
    value into ``cues.fg.floor_z`` and ``fitness.floor_z``, which read it.
    """

    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    cues: CueConfig = field(default_factory=_default_cues)
    fitness: FitnessConfig = field(default_factory=_default_fitness)

    @classmethod
    def of(cls, tracker: TrackerConfig, cues: CueConfig | None = None,
           fitness: FitnessConfig | None = None) -> RunConfig:
        """The tree of the three parts (defaults for the ones not given), with the tracker's
        floor height copied into the cues and the fitness when it is not 0."""
        cc = cues if cues is not None else _default_cues()
        fc = fitness if fitness is not None else _default_fitness()
        if tracker.floor_z != 0.0:  # the floor the subject stands on: prior, shadow check
            fc = replace(fc, floor_z=tracker.floor_z)
            cc = replace(cc, fg=replace(cc.fg, floor_z=tracker.floor_z))
        return cls(tracker, cc, fc)

    def optimiser(self) -> OptimiserSpec:
        """The optimiser's settings (method, swarm sizes, iterations, layers, tables)."""
        from swarmcap.optim.frame import OptimiserSpec

        t = self.tracker
        return OptimiserSpec(method=t.method, particles=t.particles, iterations=t.iterations,
                             budgets=t.budgets(), apf_layers=t.apf_layers, glpso=t.glpso,
                             apf=t.apf, sigma=t.sigma)

    def with_tracker(self, tracker: TrackerConfig) -> RunConfig:
        """The same cues and fitness with another tracker config (floor height re-applied)."""
        return RunConfig.of(tracker, self.cues, self.fitness)

    def with_options(self, **options: OptionValue) -> RunConfig:
        """:meth:`TrackerConfig.with_options` on the tracker part."""
        return self.with_tracker(self.tracker.with_options(**options))

    def with_coarse_fraction(self, fraction: float) -> RunConfig:
        """The same settings with ``tracker.glpso.coarse_fraction`` = ``fraction``.

        Raises
        ------
        InputError
            Outside ``[0, 0.9]``.
        """
        check_range("coarse_fraction", fraction, (0.0, 0.9), option="--coarse-fraction")
        f = float(fraction)
        t = self.tracker
        return self.with_tracker(replace(t, glpso=replace(t.glpso, coarse_fraction=f)))

    def to_dict(self) -> dict[str, Any]:
        """``{"tracker": …, "cues": …, "fitness": …}``, plain and TOML-ready."""
        from swarmcap.config import config_to_dict

        return {"tracker": self.tracker.to_dict(), "cues": config_to_dict(self.cues),
                "fitness": config_to_dict(self.fitness)}

    def fingerprint_dict(self) -> dict[str, Any]:
        """The settings a run's poses depend on (:meth:`TrackerConfig.result_dict`, all of
        the cues and the fitness): a resumed run must share them."""
        d = self.to_dict()
        d["tracker"] = self.tracker.result_dict()
        return d

    @classmethod
    def from_dict(cls, d: TomlTable, where: str = "") -> RunConfig:
        """From ``{"tracker": …, "cues": …, "fitness": …}`` (a missing table: defaults;
        ``run.toml``'s record tables are ignored, any other key raises InputError)."""
        from swarmcap.config import config_from_dict, unknown_keys_message
        from swarmcap.cues import CueConfig
        from swarmcap.fitness import FitnessConfig

        where = where or "config"
        unknown = sorted(set(d) - set(SETTINGS_TABLES) - set(RUN_RECORD_TABLES))
        if unknown:
            raise InputError(unknown_keys_message(where, unknown, list(SETTINGS_TABLES)))

        def table(key: str) -> TomlTable | None:
            v = d.get(key)
            if v is None or isinstance(v, Mapping):
                return v
            raise InputError(f"{where}: {key}: expected a table, got {v!r}")

        tracker = TrackerConfig.from_dict(table("tracker"), where=f"{where}: [tracker]")
        cues = config_from_dict(CueConfig, table("cues"), where=f"{where}: [cues]")
        fitness = config_from_dict(FitnessConfig, table("fitness"), where=f"{where}: [fitness]")
        if cues.edge_cap_px <= fitness.edge_trunc:  # distances are stored up to the cap
            raise InputError(f"{where}: [cues] edge_cap_px = {cues.edge_cap_px} must exceed "
                             f"[fitness] edge_trunc = {fitness.edge_trunc:g}")
        return cls.of(tracker, cues, fitness)

    @classmethod
    def from_file(cls, path: Path) -> RunConfig:
        """A settings TOML: ``[tracker]``, ``[cues]``, ``[fitness]`` tables (e.g. a run's
        ``run.toml``), or a file of tracker keys only (no table)."""
        from swarmcap.io.runfiles import read_toml_file

        doc = read_toml_file(path, "tracker config")
        if not any(k in doc for k in SETTINGS_TABLES):
            return cls.of(TrackerConfig.from_dict(doc, where=f"{path}:"))
        return cls.from_dict(doc, where=str(path))

    def write_toml(self, path: Path) -> None:
        """Write the tree as a TOML file that :meth:`from_file` reads back."""
        import tomli_w

        from swarmcap.io.calibration import atomic_write_bytes

        atomic_write_bytes(path, tomli_w.dumps(self.to_dict()).encode())


REALTIME_MAX_SIDE = 480
"""Largest image side [px] ``--realtime`` tracks at."""
REALTIME_COARSE_FRACTION = 0.5
"""``--realtime``'s share of every stage's first iterations scored at half resolution."""
REALTIME_OPTIONS: dict[str, OptionValue] = {
    "method": "glpso", "particles": 100, "iterations": 10, "overlay_every": 0,
    "overlay_videos": False, "checkpoint_every": 100}
"""``--realtime``'s tracker options (besides the working scale and the coarse fraction)."""


def realtime_config(base: RunConfig, sizes: list[tuple[int, int]]) -> RunConfig:
    """``base`` with the ``--realtime`` preset: :data:`REALTIME_OPTIONS`, a working scale that
    brings the larger image side to :data:`REALTIME_MAX_SIDE` px or less (halving), and
    :data:`REALTIME_COARSE_FRACTION`.  Options given on the command line are applied after
    it and replace its values."""
    from swarmcap.io.scaled import auto_scale

    run = base.with_options(**REALTIME_OPTIONS,
                            work_scale=auto_scale(list(sizes), REALTIME_MAX_SIDE))
    return run.with_coarse_fraction(REALTIME_COARSE_FRACTION)
