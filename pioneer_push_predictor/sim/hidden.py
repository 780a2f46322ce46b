"""Hidden physics of a push: what the simulated world knows and no predictor sees.

Two worlds (:class:`WorldKind`):

- ``nominal``: the world the models are trained in. The object has its file's mass, its
  centre of mass at the geometric centre, one friction coefficient for every contact pair
  (robot–object and object–ground, uniform in the world's friction range per push, or the
  file's ``friction``), MuJoCo's default contact softness and no torsional friction.
- ``perturbed``: every push draws its own :class:`HiddenParams` from
  :data:`PERTURBED_RANGES` — mass, centre-of-mass offset, ground and bumper friction,
  torsional friction and contact softness — and every camera shot uses a worse depth
  camera (:data:`PERTURBED_NOISE`: twice the axial noise, with the disparity quantisation
  of a Kinect v1) on a mount of random height and pitch (:class:`ViewRanges`), so that
  tall objects show no top face or only a sliver of it.

A **world file** (YAML, :func:`load_world_file`) describes a world of one's own: the
perturbed world with some of its ranges replaced, and its camera or the nominal one.
:func:`resolve_world` takes any of the three (a name, a file, a :class:`WorldPhysics`).

Every range, with the reason for it, is in ``docs/perturbed_world.md``; :func:`ranges_dict`
writes them into an evaluation's output.
"""

from __future__ import annotations

import functools
import os
from dataclasses import asdict, dataclass, field, fields, replace
from enum import Enum
from pathlib import Path

import numpy as np
import yaml

from pioneer_push_predictor.camera import DEFAULT_MOUNT_XYZRPY, CameraMount, DepthNoise
from pioneer_push_predictor.rng import RngLike, as_generator
from pioneer_push_predictor.sim.errors import SimError

#: MuJoCo's default contact softness: ``solref`` (time constant s, damping ratio) and
#: ``solimp`` (dmin, dmax, width m, midpoint, power).
DEFAULT_SOLREF = (0.02, 1.0)
DEFAULT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
#: The range of the contact friction sampled per push (robot–object and object–ground; the
#: paper's), and of the perturbed world's ground friction.
DEFAULT_FRICTION_RANGE = (0.15, 0.35)
#: Torsional friction written into the pairs of the nominal world (inactive: condim 3).
NOMINAL_TORSION = 0.005
#: Contact dimensions: 3 = sliding friction only, 4 = sliding + torsional.
CONDIM_SLIDING = 3
CONDIM_TORSIONAL = 4


class WorldKind(Enum):
    """Which hidden physics a world has (see the module docstring)."""

    NOMINAL = "nominal"
    PERTURBED = "perturbed"


def parse_world(name: str | WorldKind) -> WorldKind:
    """``"nominal"``/``"perturbed"`` → :class:`WorldKind`; :class:`SimError` naming the
    choices otherwise."""
    if isinstance(name, WorldKind):
        return name
    try:
        return WorldKind(name)
    except ValueError:
        choices = ", ".join(k.value for k in WorldKind)
        msg = f"unknown world {name!r}; choose one of {choices}"
        raise SimError(msg) from None


@dataclass(frozen=True)
class HiddenParams:
    """The physics of one push. ``mass`` (kg; None: the object file's), ``com_offset``
    ``(3,)`` m in the object frame (z up), ``ground_friction`` and ``bumper_friction``
    (sliding coefficients of the object–ground and robot–object pairs), ``torsion`` (m,
    torsional friction of the object–ground pairs; 0: none, condim 3), ``solref`` /
    ``solimp`` of the ground pairs and ``bumper_solref`` / ``bumper_solimp`` of the
    robot–object pairs (MuJoCo's meaning)."""

    ground_friction: float
    bumper_friction: float
    mass: float | None = None
    com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torsion: float = 0.0
    solref: tuple[float, float] = DEFAULT_SOLREF
    solimp: tuple[float, float, float, float, float] = DEFAULT_SOLIMP
    bumper_solref: tuple[float, float] = DEFAULT_SOLREF
    bumper_solimp: tuple[float, float, float, float, float] = DEFAULT_SOLIMP

    def __post_init__(self) -> None:
        for name in ("ground_friction", "bumper_friction"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                msg = f"{name} must be positive and finite, got {value}"
                raise SimError(msg)
        if self.mass is not None and not (np.isfinite(self.mass) and self.mass > 0.0):
            msg = f"mass must be positive and finite, got {self.mass}"
            raise SimError(msg)
        if not (np.isfinite(self.torsion) and self.torsion >= 0.0):
            msg = f"torsion must be >= 0, got {self.torsion}"
            raise SimError(msg)
        if not np.all(np.isfinite(self.com_offset)) or len(self.com_offset) != 3:
            msg = f"com_offset must be 3 finite numbers, got {self.com_offset}"
            raise SimError(msg)

    @classmethod
    def nominal(cls, friction: float, mass: float | None = None) -> HiddenParams:
        """The nominal world's physics: one friction for every pair, defaults elsewhere."""
        return cls(float(friction), float(friction), mass)

    def as_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class PerturbationRanges:
    """Where the perturbed world draws each push's :class:`HiddenParams` (uniform unless
    said otherwise; reasons in ``docs/perturbed_world.md``).

    ``mass`` kg, log-uniform; ``com_horizontal`` m, the offset's radius (uniform over the
    disc); ``com_vertical`` m, ±; ``ground_friction``, ``bumper_friction``; ``torsion`` m;
    ``time_constant`` s and ``damping_ratio`` (solref); ``dmin``, ``dmax`` and ``width`` m
    (solimp; midpoint and power stay MuJoCo's). Contact softness is drawn separately for
    the ground pairs and the bumper pairs. ``com_margin``: the centre of mass stays this
    far (m) inside the object's height.
    """

    mass: tuple[float, float] = (0.3, 1.5)
    com_horizontal: float = 0.02
    com_vertical: float = 0.03
    com_margin: float = 0.02
    ground_friction: tuple[float, float] = DEFAULT_FRICTION_RANGE
    bumper_friction: tuple[float, float] = (0.2, 0.6)
    torsion: tuple[float, float] = (0.0, 0.005)
    time_constant: tuple[float, float] = (0.01, 0.04)
    damping_ratio: tuple[float, float] = (0.7, 1.2)
    dmin: tuple[float, float] = (0.85, 0.95)
    dmax: tuple[float, float] = (0.95, 0.99)
    width: tuple[float, float] = (0.0005, 0.005)

    def sample(self, height: float, rng: RngLike = None) -> HiddenParams:
        """One push's physics for an object ``height`` m tall."""
        gen = as_generator(rng)
        lo, hi = np.log(self.mass)
        mass = float(np.exp(gen.uniform(lo, hi)))
        radius = self.com_horizontal * np.sqrt(gen.uniform())
        angle = gen.uniform(0.0, 2.0 * np.pi)
        dz_max = min(self.com_vertical, max(0.0, 0.5 * height - self.com_margin))
        dz = gen.uniform(-dz_max, dz_max)
        offset = (float(radius * np.cos(angle)), float(radius * np.sin(angle)), float(dz))

        def softness() -> tuple[tuple[float, float], tuple[float, ...]]:
            solref = (
                float(gen.uniform(*self.time_constant)),
                float(gen.uniform(*self.damping_ratio)),
            )
            dmin = float(gen.uniform(*self.dmin))
            dmax = float(max(dmin, gen.uniform(*self.dmax)))
            solimp = (dmin, dmax, float(gen.uniform(*self.width)), *DEFAULT_SOLIMP[3:])
            return solref, solimp

        ground_ref, ground_imp = softness()
        bumper_ref, bumper_imp = softness()
        return HiddenParams(
            ground_friction=float(gen.uniform(*self.ground_friction)),
            bumper_friction=float(gen.uniform(*self.bumper_friction)),
            mass=mass,
            com_offset=offset,
            torsion=float(gen.uniform(*self.torsion)),
            solref=ground_ref,
            solimp=ground_imp,  # type: ignore[arg-type]
            bumper_solref=bumper_ref,
            bumper_solimp=bumper_imp,  # type: ignore[arg-type]
        )


@dataclass(frozen=True)
class ViewRanges:
    """Where the perturbed world's camera sits for a shot: mount ``height`` (m, optical
    centre above the ground), ``distance`` (m, ground distance from the camera to the
    object's centre), the pitch aimed at ``aim_height`` (m) on the object plus a ``jitter``
    (rad, ±), the mount's ``x`` on the robot (m, as the default mount)."""

    height: tuple[float, float] = (0.30, 0.90)
    distance: tuple[float, float] = (0.9, 1.5)
    aim_height: float = 0.1
    jitter: float = float(np.deg2rad(4.0))
    x: float = DEFAULT_MOUNT_XYZRPY[0]

    def sample(self, rng: RngLike = None) -> tuple[CameraMount, float]:
        """A mount and the distance (m) of ``base_link`` from the object's centre."""
        gen = as_generator(rng)
        z = float(gen.uniform(*self.height))
        dist = float(gen.uniform(*self.distance))
        pitch = float(
            np.arctan2(z - self.aim_height, dist) + gen.uniform(-self.jitter, self.jitter)
        )
        mount = CameraMount(xyz_rpy=(self.x, 0.0, z, 0.0, pitch, 0.0))
        return mount, dist - self.x


#: The perturbed world's ranges (fixed before any evaluation; see docs/perturbed_world.md).
PERTURBED_RANGES = PerturbationRanges()
PERTURBED_VIEWS = ViewRanges()
#: Kinect v1: disparity in 1/8 px steps (Khoshelham & Elberink 2012) with f·b = 575.8 px ×
#: 0.075 m; axial noise twice the nominal camera's.
KINECT_V1_BASELINE = 0.075
KINECT_V1_DISPARITY_STEP = 0.125
PERTURBED_NOISE = DepthNoise(
    scale=2.0, disparity_step=KINECT_V1_DISPARITY_STEP, baseline=KINECT_V1_BASELINE
)


@dataclass(frozen=True)
class WorldPhysics:
    """How a world draws its hidden physics and its camera. ``random_views``: a perturbed
    world draws a camera mount per shot from ``views`` (else the default mount);
    ``source``: the world file it was read from ("" for the named worlds)."""

    kind: WorldKind = WorldKind.NOMINAL
    ranges: PerturbationRanges = field(default_factory=PerturbationRanges)
    views: ViewRanges = field(default_factory=ViewRanges)
    noise: DepthNoise = field(default_factory=DepthNoise)
    random_views: bool = True
    source: str = ""

    @classmethod
    def of(cls, kind: WorldKind | str) -> WorldPhysics:
        kind = parse_world(kind)
        if kind is WorldKind.PERTURBED:
            return cls(kind, PERTURBED_RANGES, PERTURBED_VIEWS, PERTURBED_NOISE)
        return cls(kind)

    @property
    def name(self) -> str:
        """The world file, or the world's kind."""
        return self.source or self.kind.value


#: The keys a world file may hold (see :func:`load_world_file`).
WORLD_FILE_KEYS = ("description", "hidden", "camera", "views", "noise")
#: Bounds no world file may leave, with the reason: MuJoCo's contact stays stable with a
#: time constant of at least twice the 2 ms physics step; softness's dmin/dmax are
#: impedances in (0, 1); the camera must see the object from inside the features' region
#: of interest.
_POSITIVE = ("mass", "ground_friction", "bumper_friction", "damping_ratio", "width")
_UNIT = ("dmin", "dmax")
MIN_TIME_CONSTANT = 0.004
VIEW_HEIGHT_RANGE = (0.1, 2.0)
VIEW_DISTANCE_RANGE = (0.5, 2.5)


def _pair_of(value, what: str) -> tuple[float, float]:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = (value, value)
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        msg = f"{what} must be a number or [low, high], got {value!r}"
        raise SimError(msg) from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
        msg = f"{what} must be finite with low <= high, got [{lo}, {hi}]"
        raise SimError(msg)
    return lo, hi


def _number_of(value, what: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        msg = f"{what} must be a number, got {value!r}"
        raise SimError(msg) from None
    if not np.isfinite(number):
        msg = f"{what} must be finite, got {value!r}"
        raise SimError(msg)
    return number


def _overrides(base, section, what: str) -> dict:
    """``section`` (a mapping from a world file) as keyword arguments replacing fields of
    the dataclass instance ``base``: pairs stay pairs, numbers stay numbers."""
    if section is None:
        return {}
    if not isinstance(section, dict):
        msg = f"{what} must be a mapping of names to values, got {section!r}"
        raise SimError(msg)
    known = {f.name: getattr(base, f.name) for f in fields(base)}
    out: dict[str, object] = {}
    for key, value in section.items():
        if key not in known:
            msg = f"{what}: unknown key {key!r}; known: {', '.join(known)}"
            raise SimError(msg)
        if isinstance(known[key], tuple):
            out[key] = _pair_of(value, f"{what}.{key}")
        else:
            out[key] = _number_of(value, f"{what}.{key}")
    return out


def _check_ranges(ranges: PerturbationRanges, views: ViewRanges, noise: DepthNoise) -> None:
    for name in _POSITIVE:
        if getattr(ranges, name)[0] <= 0.0:
            msg = f"hidden.{name} must be positive, got {list(getattr(ranges, name))}"
            raise SimError(msg)
    for name in _UNIT:
        lo, hi = getattr(ranges, name)
        if not (0.0 < lo and hi < 1.0):
            msg = f"hidden.{name} must lie in (0, 1), got {[lo, hi]}"
            raise SimError(msg)
    if ranges.time_constant[0] < MIN_TIME_CONSTANT:
        msg = (
            f"hidden.time_constant must be >= {MIN_TIME_CONSTANT} s (twice the physics "
            f"step, else contacts go unstable), got {list(ranges.time_constant)}"
        )
        raise SimError(msg)
    for name in ("com_horizontal", "com_vertical", "com_margin"):
        if getattr(ranges, name) < 0.0:
            msg = f"hidden.{name} must be >= 0, got {getattr(ranges, name)}"
            raise SimError(msg)
    if ranges.torsion[0] < 0.0:
        msg = f"hidden.torsion must be >= 0, got {list(ranges.torsion)}"
        raise SimError(msg)
    for name, (lo, hi) in (("height", VIEW_HEIGHT_RANGE), ("distance", VIEW_DISTANCE_RANGE)):
        a, b = getattr(views, name)
        if not (lo <= a and b <= hi):
            msg = f"views.{name} must lie within [{lo}, {hi}] m, got {[a, b]}"
            raise SimError(msg)
    if noise.scale < 0.0 or noise.disparity_step < 0.0:
        msg = f"noise.scale and noise.disparity_step must be >= 0, got {noise}"
        raise SimError(msg)


def load_world_file(path: str | os.PathLike) -> WorldPhysics:
    """A world of one's own from a YAML file::

        description: heavier, grippier objects      # optional, for the reader
        hidden:                                     # per push: [low, high] or a number
          mass: [1.0, 3.0]                          # any PerturbationRanges field
          ground_friction: [0.3, 0.6]
        camera: perturbed                           # perturbed (default) | nominal
        views: {height: [0.5, 0.9]}                 # ViewRanges fields (perturbed camera)
        noise: {scale: 1.5}                         # DepthNoise fields

    Every push draws its hidden physics as the perturbed world does, from the perturbed
    world's ranges with the file's ``hidden`` ones in their place. ``camera: perturbed``
    takes the perturbed world's camera (random mount, noisier and quantised depth) with
    ``views`` and ``noise`` replacing its values; ``camera: nominal`` the default mount and
    the nominal camera's noise (``noise`` still applies). :class:`SimError` names what is
    wrong with a file."""
    file = Path(path)
    try:
        text = file.read_text(encoding="utf-8")
    except OSError as err:
        msg = f"cannot read world file {str(file)!r}: {err.strerror or err}"
        raise SimError(msg) from err
    return _parse_world_file(str(file), text)


@functools.lru_cache(maxsize=16)
def _parse_world_file(source: str, text: str) -> WorldPhysics:
    # Cached by the file's name and text: an edited file is parsed again.
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as err:
        msg = f"world file {source!r} is not valid YAML: {err}"
        raise SimError(msg) from err
    if doc is None:
        doc = {}
    if not isinstance(doc, dict):
        msg = f"world file {source!r} must be a mapping with keys {', '.join(WORLD_FILE_KEYS)}"
        raise SimError(msg)
    unknown = sorted(set(doc) - set(WORLD_FILE_KEYS))
    if unknown:
        msg = (
            f"world file {source!r}: unknown key(s) {', '.join(map(str, unknown))}; "
            f"known: {', '.join(WORLD_FILE_KEYS)}"
        )
        raise SimError(msg)
    camera = str(doc.get("camera", WorldKind.PERTURBED.value))
    if camera not in (WorldKind.PERTURBED.value, WorldKind.NOMINAL.value):
        msg = f"world file {source!r}: camera must be perturbed or nominal, got {camera!r}"
        raise SimError(msg)
    perturbed_camera = camera == WorldKind.PERTURBED.value
    try:
        ranges = replace(
            PERTURBED_RANGES, **_overrides(PERTURBED_RANGES, doc.get("hidden"), "hidden")
        )
        views = replace(PERTURBED_VIEWS, **_overrides(PERTURBED_VIEWS, doc.get("views"), "views"))
        base_noise = PERTURBED_NOISE if perturbed_camera else DepthNoise()
        noise = replace(base_noise, **_overrides(base_noise, doc.get("noise"), "noise"))
        _check_ranges(ranges, views, noise)
    except SimError as err:
        msg = f"world file {source!r}: {err}"
        raise SimError(msg) from None
    return WorldPhysics(WorldKind.PERTURBED, ranges, views, noise, perturbed_camera, source)


def resolve_world(world: WorldKind | WorldPhysics | str | os.PathLike) -> WorldPhysics:
    """The physics of ``world``: a :class:`WorldPhysics` as it is, ``nominal`` /
    ``perturbed`` (name or kind), or a world file (``.yaml``, :func:`load_world_file`).
    :class:`SimError` naming the choices otherwise."""
    if isinstance(world, WorldPhysics):
        return world
    if isinstance(world, WorldKind):
        return WorldPhysics.of(world)
    name = os.fspath(world)
    if name in {k.value for k in WorldKind}:
        return WorldPhysics.of(name)
    if Path(name).suffix in (".yaml", ".yml") or Path(name).is_file():
        return load_world_file(name)
    choices = ", ".join(k.value for k in WorldKind)
    msg = f"unknown world {name!r}; choose one of {choices} or a world file (.yaml)"
    raise SimError(msg)


def ranges_dict(world: WorldKind | WorldPhysics | str) -> dict:
    """The hidden-physics ranges of a world, for an evaluation's ``protocol``."""
    physics = resolve_world(world)
    if physics.kind is WorldKind.NOMINAL:
        return {
            "world": physics.kind.value,
            "hidden": "friction of every pair uniform in the friction range per push; "
            "the object file's mass; centred centre of mass; MuJoCo's default softness",
            "noise": asdict(physics.noise),
        }
    out = {
        "world": physics.name,
        "ranges": asdict(physics.ranges),
        "views": asdict(physics.views) if physics.random_views else "the default mount",
        "noise": asdict(physics.noise),
    }
    if physics.source:
        out["file"] = physics.source
    return out


def mark_offset_frame(model, body: int, hidden: HiddenParams, compiled: tuple[int, int]) -> None:
    """Tell MuJoCo that ``body``'s inertial frame is off its body frame when ``hidden``
    moves the centre of mass (the compiler may mark a centred body "same frame" and
    "simple", and then ignores ``body_ipos``); ``compiled``: the body's compiled
    ``(sameframe, simple)``, restored when the centre of mass is not moved."""
    import mujoco

    if any(abs(c) > 0.0 for c in hidden.com_offset):
        model.body_sameframe[body] = mujoco.mjtSameFrame.mjSAMEFRAME_NONE
        model.body_simple[body] = 0
    else:
        model.body_sameframe[body], model.body_simple[body] = compiled
