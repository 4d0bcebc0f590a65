"""The validated configuration of the course-keeping co-simulation.

Every keyword of :class:`envs.CourseKeepingEnv` and :class:`envs.CourseKeepingVectorEnv` is
resolved and checked here, at construction, into one frozen :class:`CourseKeepingConfig`: a
preset name becomes a :class:`plant.Ship`, a position and date become a WMM field, a deviation
card becomes a :class:`compass.ShipMagnetism`. A bad keyword raises a ValueError or TypeError
that names it, its value and what is allowed, before any environment state exists.

Also here: the scenario (distribution of the initial heading and of the ordered course change),
the rate gyro, and the per-episode domain randomisation (of the deviation coefficients and of the
sea state). Units are SI and radians; degrees only in names ending in _deg.

Default choices and why:

- ship: the Mariner class cargo ship (plant preset "mariner", second-order Nomoto, Fossen 2011);
- field: WMM2025 in the Strait of Dover (51.0 N, 1.5 E) on 2026-01-01 (H about 19.8 uT, dip
  about 66 deg, declination about 1.6 deg E: a real, steep-dip place where heeling error matters);
- deviation card: A = 0.5, B = 3.0, C = -2.0, D = 1.5, E = 0.5 deg, with J = 1.0 (a compensated
  steel ship's residual deviation of a few degrees and a moderate heeling error);
- sea: significant wave height 2.5 m, peak period 8 s (WMO sea state 4, "moderate"), waves from
  045 deg (NED; the initial heading is drawn uniform, so they meet the ship from any side);
- dt = 1.0 s: the Mariner's fastest yaw time constant is T2 = 7.8 s and its (estimated) roll
  period 15 s, so 1 s resolves both; the ship's linear dynamics are discretised exactly (zero-order
  hold) whatever dt is, and 1 Hz is a usual autopilot control rate;
- episode 600 s (600 steps): a tuned PD settles a course change of up to 45 deg within a few
  minutes, the rest is course keeping in waves;
- weight lambda = 0.1, the default of autopilot's tuning (so the return of a learned policy and
  the tuned PD's J compare on one number).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import itertools
import math
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from numbers import Integral
from typing import Any

import numpy as np

import compass
import plant

# compass's scalar check (finite real, optional > 0 / >= 0, a clear error naming the keyword);
# envs may import compass, so no copy of it here.
from compass._checks import real_scalar as _real

from .turns import TurnReference, check_schedule

HEADING_MODES = ("gimballed", "strapdown", "tilt-compensated", "calibrated")
"""The compass's heading computations (see compass.ElectronicCompass)."""

RATE_SOURCES = ("gyro", "compass")
"""Where the observed rate of turn comes from: a rate gyro, or the differentiated compass heading."""

DEFAULT_POSITION = (51.0, 1.5)
"""Default position for the WMM field: the Strait of Dover, (latitude_deg, longitude_deg)."""

DEFAULT_DATE = _dt.date(2026, 1, 1)
"""Default date for the WMM field."""

DEFAULT_DEVIATION_CARD = {"A": 0.5, "B": 3.0, "C": -2.0, "D": 1.5, "E": 0.5, "J": 1.0}
"""Default deviation card: A..E in degrees, J (heeling error coefficient) dimensionless."""

DEFAULT_WEIGHT = 0.1
"""Default lambda of the cost integrand e^2 + lambda delta^2."""

DEFAULT_EPISODE_DURATION = 600.0
"""Default episode length, s (round(600 / dt) steps)."""

EPISODE_LENGTH_KEYWORDS = ("episode_duration", "episode_steps", "max_episode_steps")
"""The keywords that give the episode's length: in s, in steps, and in steps under gymnasium's name."""

DEFAULT_SEA_STATE = plant.SeaState(significant_height=2.5, peak_period=8.0, direction=math.radians(45.0))
"""Default sea: moderate (WMO sea state 4, Hs 2.5 m, Tp 8 s), waves from 045 deg."""

ROUGH_SEA_STATE = dataclasses.replace(DEFAULT_SEA_STATE, significant_height=4.0, peak_period=10.0)
"""The sea of the rough-sea environment: rough (WMO sea state 5, Hs 4 m, Tp 10 s), from the default
sea's direction. The initial heading is drawn from the whole compass card, so every encounter angle
is sailed in either sea; keeping the direction (and the number of wave components) makes an
episode of the rough sea the default's episode with the same seed (initial heading, course change,
wave phases, sensor noise) in higher waves, and the two environments compare seed by seed."""

MIN_DT = 1e-3
"""Shortest control period, s (1 kHz, beyond any marine autopilot's loop; a shorter one makes the
compass-differentiated rate of turn and the episode's step count meaningless)."""

MAX_WEIGHT = 1e6
"""Largest rudder weight lambda: beyond it J is the rudder's alone (and overflows towards inf)."""

NOISE_CHANNELS = 6
"""Standard-normal draws per step and sub-environment: magnetometer x, y, z, roll, pitch, rate gyro."""


def _interval(name: str, value: object, *, nonnegative: bool = False) -> tuple[float, float]:
    """``value`` as a (low, high) pair of finite floats with low <= high."""
    if isinstance(value, str | bytes) or not isinstance(value, Sequence) or len(value) != 2:
        raise TypeError(f"{name} must be a (low, high) pair of numbers, got {value!r}")
    low = _real(f"{name}[0]", value[0], nonnegative=nonnegative)
    high = _real(f"{name}[1]", value[1], nonnegative=nonnegative)
    if low > high:
        raise ValueError(f"{name} must have low <= high, got {value!r}")
    return low, high


@dataclass(frozen=True)
class Scenario:
    """The course change each episode begins with.

    At each reset the ship sails at its speed on an initial heading psi_0, drawn uniform in
    ``initial_heading``, with zero rate of turn and rudder; the ordered course is
    psi_ref = psi_0 + s * c, with c drawn uniform in ``course_change`` and s = +1, or, when
    ``either_side`` is True, s = +1 or -1 with equal probability. Every reset draws the same three
    uniforms whatever the settings (so two configurations share their random streams).

    Parameters
    ----------
    initial_heading : (float, float), optional
        Range of the initial true heading, rad. Default (0, 2 pi): any heading.
    course_change : (float, float), optional
        Range of the ordered course change, rad, within [-pi, pi]. Default (5 deg, 45 deg).
    either_side : bool, optional
        Change course to port or starboard at random (default True).

    Examples
    --------
    A fixed 10 deg course change to starboard from north, as in a step-response test:

    >>> Scenario.fixed(0.0, math.radians(10.0))
    Scenario(initial_heading=(0.0, 0.0), course_change=(0.17453292519943295, 0.17453292519943295), \
either_side=False)
    """

    initial_heading: tuple[float, float] = (0.0, 2.0 * math.pi)
    course_change: tuple[float, float] = (math.radians(5.0), math.radians(45.0))
    either_side: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "initial_heading", _interval("initial_heading", self.initial_heading))
        change = _interval("course_change", self.course_change)
        if not (-math.pi <= change[0] and change[1] <= math.pi):
            raise ValueError(f"course_change must lie within [-pi, pi] rad, got {self.course_change!r}")
        object.__setattr__(self, "course_change", change)
        if not isinstance(self.either_side, bool):
            raise TypeError(f"either_side must be a bool, got {self.either_side!r}")

    @classmethod
    def fixed(cls, initial_heading: float, course_change: float) -> Scenario:
        """Always the same initial heading and course change (rad)."""
        h = _real("initial_heading", initial_heading)
        c = _real("course_change", course_change)
        return cls(initial_heading=(h, h), course_change=(c, c), either_side=False)

    @classmethod
    def from_degrees(cls, initial_heading_deg: tuple[float, float] = (0.0, 360.0),
                     course_change_deg: tuple[float, float] = (5.0, 45.0),
                     either_side: bool = True) -> Scenario:
        """The same in degrees (the user's edge)."""
        h = _interval("initial_heading_deg", initial_heading_deg)
        c = _interval("course_change_deg", course_change_deg)
        return cls(initial_heading=(math.radians(h[0]), math.radians(h[1])),
                   course_change=(math.radians(c[0]), math.radians(c[1])), either_side=either_side)


@dataclass(frozen=True)
class RateGyro:
    """A rate-of-turn sensor: the true rate of turn plus a constant bias and white noise.

    Parameters
    ----------
    noise : float, optional
        Standard deviation of the white noise of each sample, rad/s (>= 0). Default 0.02 deg/s
        (an assumed value for a good marine rate sensor sampled at about 1 Hz).
    bias : float, optional
        Constant error, rad/s. Default 0.
    """

    noise: float = math.radians(0.02)
    bias: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise", _real("gyro.noise", self.noise, nonnegative=True))
        object.__setattr__(self, "bias", _real("gyro.bias", self.bias))

    @classmethod
    def perfect(cls) -> RateGyro:
        """A noise-free, unbiased rate gyro."""
        return cls(noise=0.0, bias=0.0)


@dataclass(frozen=True)
class Randomisation:
    """Per-episode domain randomisation, drawn for each sub-environment from its own Generator.

    At each reset: each deviation coefficient A..E (the card's, or the magnetism's exact ones at
    the field) is moved by an amount uniform in [-deviation, deviation] and the ship magnetism is
    rebuilt from the new card (``compass.ShipMagnetism.from_coefficients``, J kept); the sea
    state's significant wave height, peak period and wave direction are drawn uniform in their
    ranges (None keeps the configured value). Every reset draws the same eight uniforms whatever
    the settings.

    Parameters
    ----------
    deviation : float, optional
        Half-width of the uniform change of each coefficient A..E, rad (>= 0). Default 0.
    significant_wave_height : (float, float) or None, optional
        Range, m (>= 0).
    peak_period : (float, float) or None, optional
        Range, s (> 0).
    wave_direction : (float, float) or None, optional
        Range of the direction the waves come from, rad (NED, clockwise from north).
    """

    deviation: float = 0.0
    significant_wave_height: tuple[float, float] | None = None
    peak_period: tuple[float, float] | None = None
    wave_direction: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        dev = _real("randomise.deviation", self.deviation, nonnegative=True)
        if dev >= 0.5:
            raise ValueError(f"randomise.deviation must be < 0.5 rad (about 29 deg), got {self.deviation!r}")
        object.__setattr__(self, "deviation", dev)
        for name in ("significant_wave_height", "peak_period", "wave_direction"):
            value = getattr(self, name)
            if value is not None:
                pair = _interval(f"randomise.{name}", value, nonnegative=name != "wave_direction")
                if name == "peak_period" and not pair[0] > 0.0:
                    raise ValueError(f"randomise.peak_period must be > 0 s, got {value!r}")
                object.__setattr__(self, name, pair)

    @property
    def randomises_sea(self) -> bool:
        """True when any sea-state quantity is drawn per episode."""
        return any(v is not None for v in (self.significant_wave_height, self.peak_period,
                                           self.wave_direction))

    @property
    def randomises_deviation(self) -> bool:
        """True when the deviation coefficients are drawn per episode."""
        return self.deviation > 0.0

    @classmethod
    def default(cls) -> Randomisation:
        """A moderate domain randomisation: deviation +-2 deg per coefficient, Hs 0.5 to 4 m,
        peak period 6 to 11 s, waves from any direction."""
        return cls(deviation=math.radians(2.0), significant_wave_height=(0.5, 4.0),
                   peak_period=(6.0, 11.0), wave_direction=(0.0, 2.0 * math.pi))


@lru_cache(maxsize=64)
def _wmm_field(latitude_deg: float, longitude_deg: float, date: _dt.date | float) -> compass.EarthField:
    """WMM2025 evaluated once per (position, date): a sync vector env builds many identical envs."""
    return compass.EarthField.from_wmm(latitude_deg, longitude_deg, date)


def _card(value: object) -> dict[str, float]:
    """A deviation card as {"A".."E": deg, "J": ratio}; accepts a mapping or a sequence of 5 or 6."""
    keys = ("A", "B", "C", "D", "E", "J")
    if isinstance(value, Mapping):
        unknown = set(value) - set(keys)
        if unknown:
            raise ValueError(f"deviation_card has unknown keys {sorted(unknown)}; allowed: A, B, C, D, E "
                             "(degrees) and J (ratio)")
        items = {k: value.get(k, 0.0) for k in keys}
    elif isinstance(value, Sequence) and not isinstance(value, str | bytes) and len(value) in (5, 6):
        items = dict(zip(keys, (*value, 0.0) if len(value) == 5 else value, strict=True))
    else:
        raise TypeError("deviation_card must be a mapping {'A': deg, ..., 'E': deg, 'J': ratio} or a "
                        f"sequence (A, B, C, D, E[, J]) in degrees, got {value!r}")
    card = {k: _real(f"deviation_card[{k!r}]", v) for k, v in items.items()}
    for k in "ABCDE":
        if abs(card[k]) >= 30.0:
            raise ValueError(f"deviation_card[{k!r}] must lie within (-30, 30) degrees, got {card[k]!r}")
    return card


def _magnetism_from_card(field_: compass.EarthField, card: Mapping[str, float],
                         shift: Sequence[float] = (0.0,) * 5) -> compass.ShipMagnetism:
    """The Poisson model with the card's exact coefficients (deg -> rad), each moved by ``shift`` (rad)."""
    a, b, c, d, e = (math.radians(card[k]) + s for k, s in zip("ABCDE", shift, strict=True))
    return compass.ShipMagnetism.from_coefficients(field_, a, b, c, d, e, J=card.get("J", 0.0))


def _choice(name: str, value: object, allowed: Sequence[str]) -> str:
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name} must be one of {list(allowed)}, got {value!r}")
    return value


def _instance(name: str, value: object, cls: type, what: str) -> Any:
    if not isinstance(value, cls):
        raise TypeError(f"{name} must be {what}, got {value!r} of type {type(value).__name__}")
    return value


def _check_horizontal_field(field_: compass.EarthField, allow_blackout: object) -> None:
    """Refuse the WMM's blackout zone (unless allowed) and warn in its caution zone."""
    if not isinstance(allow_blackout, bool):
        raise TypeError(f"allow_blackout must be a bool, got {allow_blackout!r}")
    h = field_.horizontal
    if field_.in_blackout_zone and not allow_blackout:
        raise ValueError(f"the field's horizontal intensity H = {h * 1e6:.3g} uT is below 2 uT (the WMM's "
                         "blackout zone round the magnetic poles): a magnetic compass is unusable here; pass "
                         "allow_blackout=True to simulate it anyway")
    if field_.in_blackout_zone or field_.in_caution_zone:
        warnings.warn(f"the field's horizontal intensity H = {h * 1e6:.3g} uT is below 6 uT (the WMM's "
                      "caution zone near the magnetic poles): compass headings are degraded",
                      compass.MagneticPoleWarning, stacklevel=4)


def _check_magnetism(magnetism: compass.ShipMagnetism, field_: compass.EarthField) -> None:
    """Refuse a ship magnetism that leaves no usable compass at this field (lambda <= 0, a wound card)."""
    try:
        co = magnetism.coefficients(field_)
    except ValueError as exc:
        raise ValueError(f"magnetism gives no usable compass at this field: {exc}") from exc
    if not compass.magnetism.usable_card(*co.exact):
        raise ValueError("magnetism gives no usable compass at this field: its exact coefficients "
                         f"(A..E = {[round(math.degrees(v), 2) for v in co.exact]} deg) do not let the "
                         "compass heading turn once, forwards, with the ship")


class MagnetometerRangeWarning(UserWarning):
    """The magnetometer's range lies below the field at the compass on some headings or axes."""


def _check_range(magnetometer: compass.Magnetometer, magnetism: compass.ShipMagnetism,
                 field_: compass.EarthField) -> None:
    """Refuse a magnetometer whose x or y axis saturates on every level heading (the heading is then
    meaningless); warn where an axis saturates on some headings, or only the vertical one (heeled
    headings are then wrong)."""
    if math.isinf(magnetometer.limit):
        return
    psi = np.linspace(0.0, 2.0 * math.pi, 72, endpoint=False)
    level = np.zeros_like(psi)
    unlimited = dataclasses.replace(magnetometer, limit=math.inf, resolution=0.0, noise=0.0)
    reading = np.abs(unlimited.measure(magnetism.apply(field_.body(psi, level, level))))
    over = reading >= magnetometer.limit
    horizontal = over[:, 0] | over[:, 1]
    where = (f"magnetometer.limit (its range, +-{magnetometer.limit:.4g} T) lies below the field at the "
             f"compass (up to {float(np.max(reading)):.4g} T on an axis, level)")
    if horizontal.all():
        raise ValueError(f"{where}: its x or y axis saturates on every heading and the heading is "
                         "meaningless; give a range above the field")
    if over.any():
        share = 100.0 * np.count_nonzero(over.any(axis=1)) / psi.size
        warnings.warn(f"{where}: readings saturate on {share:.0f} % of the level headings (the vertical axis "
                      f"{'too' if horizontal.any() else 'alone'}), and the heading is wrong there or when "
                      "heeled", MagnetometerRangeWarning, stacklevel=4)


def _episode_steps(dt: float, episode_duration: object, episode_steps: object,
                   max_episode_steps: object) -> int:
    """The episode length in steps from the keywords that may give it (at most one, or ones that agree).

    ``episode_duration`` (s) gives round(episode_duration / dt) steps, ``episode_steps`` and
    ``max_episode_steps`` (gymnasium's name, which ``make_vec`` passes and ``make``'s TimeLimit
    takes) give steps; none gives the default 600 s. ``episode_duration`` and ``episode_steps``
    are exclusive; ``max_episode_steps`` beside either must give the same number of steps.
    """
    if max_episode_steps is not None and (isinstance(max_episode_steps, bool)
                                          or not isinstance(max_episode_steps, Integral)
                                          or max_episode_steps < 1):
        raise ValueError(f"max_episode_steps must be None or an int >= 1, got {max_episode_steps!r}")
    if episode_steps is not None:
        if episode_duration is not None:
            raise ValueError("give either episode_duration (s) or episode_steps, not both; got "
                             f"episode_duration={episode_duration!r}, episode_steps={episode_steps!r}")
        if isinstance(episode_steps, bool) or not isinstance(episode_steps, Integral):
            raise TypeError(f"episode_steps must be an int, got {episode_steps!r}")
        steps = int(episode_steps)
        if steps < 1:
            raise ValueError(f"episode_steps must be >= 1, got {episode_steps!r}")
        given = f"episode_steps={steps}"
    elif episode_duration is not None:
        duration = _real("episode_duration", episode_duration, positive=True)
        steps = max(1, round(duration / dt))
        given = f"episode_duration={episode_duration!r} s ({steps} steps of dt = {dt:g} s)"
    elif max_episode_steps is not None:
        return int(max_episode_steps)
    else:
        return max(1, round(DEFAULT_EPISODE_DURATION / dt))
    if max_episode_steps is not None and int(max_episode_steps) != steps:
        raise ValueError(f"max_episode_steps={max_episode_steps!r} and {given} disagree: give the episode "
                         "length once (max_episode_steps or episode_steps in steps, episode_duration in s) "
                         "or values that agree")
    return steps


@dataclass(frozen=True, eq=False)
class CourseKeepingConfig:
    """Everything one course-keeping co-simulation needs, resolved and validated.

    Build it with :meth:`from_keywords` (what the environments do with their keywords).

    Parameters
    ----------
    ship : plant.Ship
        The ship (steering model, gear, roll and pitch).
    field : compass.EarthField
        The earth's field where the ship sails (T, declination rad).
    magnetism : compass.ShipMagnetism
        The ship's magnetism at the compass (the nominal one when randomised).
    deviation_card : dict or None
        The card the magnetism was built from (degrees; J ratio), or None when given directly.
    magnetometer : compass.Magnetometer
        The magnetometer (noise, bias and range in T).
    inclinometer : compass.Inclinometer
        The inclinometer (noise and bias in rad).
    heading_mode : str
        One of HEADING_MODES.
    calibration : compass.ShipMagnetism or None
        The estimated magnetism the "calibrated" mode removes.
    sea_state : plant.SeaState
        The nominal sea (Hs m, Tp s, direction rad).
    dt : float
        Control period, s.
    episode_steps : int
        Steps per episode (truncation): from ``episode_duration`` (s), ``episode_steps`` or
        ``max_episode_steps``, the one given (or the ones given, when they agree), else
        round(600 s / dt).
    scenario : Scenario
        The initial-heading and course-change distributions, rad.
    weight : float
        lambda, 1/rad^2 * rad^2 (dimensionless weight on delta^2 against e^2).
    rate_source : str
        "gyro" or "compass".
    gyro : RateGyro
        The rate gyro (noise and bias in rad/s) when ``rate_source`` is "gyro".
    randomise : Randomisation
        What is drawn anew each episode (deviation card, sea state).
    wave_components : int
        Number of wave components per sub-environment.
    turn : envs.turns.TurnReference or None
        The reference a course change follows (bound to ``ship``): the ordered course moves from the
        heading to the set course at the preset rate; None (default) orders the set course at once
        (a step).
    course_schedule : tuple of (float, float)
        Later changes of the set course, (time s, course rad true) with increasing times: each
        followed by the reference with ``turn``, a step without; () (default) none.
    """

    ship: plant.Ship
    field: compass.EarthField
    magnetism: compass.ShipMagnetism
    deviation_card: dict | None
    magnetometer: compass.Magnetometer
    inclinometer: compass.Inclinometer
    heading_mode: str
    calibration: compass.ShipMagnetism | None
    sea_state: plant.SeaState
    dt: float
    episode_steps: int
    scenario: Scenario
    weight: float
    rate_source: str
    gyro: RateGyro
    randomise: Randomisation
    wave_components: int
    turn: TurnReference | None = None
    course_schedule: tuple[tuple[float, float], ...] = ()

    @property
    def rudder_limit(self) -> float:
        """The ship's rudder limit, rad: an action of 1 commands this angle."""
        return self.ship.gear.rudder_limit

    @property
    def episode_duration(self) -> float:
        """Episode length, s."""
        return self.episode_steps * self.dt

    @property
    def nominal_coefficients(self) -> tuple[float, float, float, float, float]:
        """Exact deviation coefficients A0..E0 (rad) of the nominal magnetism at the field."""
        return self.magnetism.coefficients(self.field).exact

    def magnetism_for(self, shift: Sequence[float]) -> compass.ShipMagnetism:
        """The ship magnetism whose coefficients A..E are the nominal ones moved by ``shift`` (rad)."""
        if self.deviation_card is not None:
            return _magnetism_from_card(self.field, self.deviation_card, shift)
        co = self.magnetism.coefficients(self.field)
        a, b, c, d, e = (v + s for v, s in zip(co.exact, shift, strict=True))
        return compass.ShipMagnetism.from_coefficients(self.field, a, b, c, d, e, J=co.J,
                                                       lambda_=co.lambda_)

    @classmethod
    def from_keywords(
        cls,
        *,
        ship: str | os.PathLike[str] | plant.Ship = "mariner",
        field: compass.EarthField | None = None,
        position: tuple[float, float] | None = None,
        date: _dt.date | float | None = None,
        magnetism: compass.ShipMagnetism | None = None,
        deviation_card: Mapping[str, float] | Sequence[float] | None = None,
        magnetometer: compass.Magnetometer | None = None,
        inclinometer: compass.Inclinometer | None = None,
        heading_mode: str = "tilt-compensated",
        calibration: compass.ShipMagnetism | None = None,
        sea_state: plant.SeaState | None = None,
        dt: float = 1.0,
        episode_duration: float | None = None,
        episode_steps: int | None = None,
        max_episode_steps: int | None = None,
        scenario: Scenario | None = None,
        weight: float = DEFAULT_WEIGHT,
        rate_source: str = "gyro",
        gyro: RateGyro | None = None,
        randomise: Randomisation | bool | None = None,
        wave_components: int = 16,
        allow_blackout: bool = False,
        turn: TurnReference | None = None,
        course_schedule: Sequence[tuple[float, float]] | None = None,
    ) -> CourseKeepingConfig:
        """Resolve and validate the environments' keywords (documented in CourseKeepingEnv).

        Where the field's horizontal intensity is below 6 uT (the WMM's caution zone round the
        magnetic poles) a :class:`compass.MagneticPoleWarning` is emitted; below 2 uT (its
        blackout zone, where a magnetic compass is unusable) the field is refused unless
        ``allow_blackout=True``.
        """
        # ship
        ship_ = plant.as_ship(ship, "ship")  # a Ship, a preset name or a ship file's path
        if not math.isfinite(ship_.gear.rudder_limit):
            raise ValueError("ship.gear.rudder_limit must be finite: the action is a fraction of it (use a "
                             "large finite limit for a gear without saturation), got "
                             f"{ship_.gear.rudder_limit!r}")
        # field
        if field is not None:
            if position is not None or date is not None:
                raise ValueError("give either field or position (and date), not both; got field="
                                 f"{field!r}, position={position!r}, date={date!r}")
            field_ = _instance("field", field, compass.EarthField, "a compass.EarthField")
        else:
            if date is not None and position is None:
                raise ValueError(f"date={date!r} needs a position=(latitude_deg, longitude_deg) too")
            pos = DEFAULT_POSITION if position is None else position
            if isinstance(pos, str | bytes) or not isinstance(pos, Sequence) or len(pos) != 2:
                raise TypeError(f"position must be (latitude_deg, longitude_deg), got {position!r}")
            lat = _real("position[0] (latitude_deg)", pos[0])
            lon = _real("position[1] (longitude_deg)", pos[1])
            when = DEFAULT_DATE if date is None else date
            try:
                field_ = _wmm_field(lat, lon, when)
            except (ValueError, TypeError) as exc:
                raise type(exc)(f"position={position!r}, date={date!r}: {exc}") from exc
        _check_horizontal_field(field_, allow_blackout)
        # magnetism
        card = None
        if magnetism is not None:
            if deviation_card is not None:
                raise ValueError("give either magnetism or deviation_card, not both; got magnetism="
                                 f"{magnetism!r}, deviation_card={deviation_card!r}")
            magnetism_ = _instance("magnetism", magnetism, compass.ShipMagnetism, "a compass.ShipMagnetism")
            _check_magnetism(magnetism_, field_)
        else:
            card = _card(DEFAULT_DEVIATION_CARD if deviation_card is None else deviation_card)
            try:
                magnetism_ = _magnetism_from_card(field_, card)
            except (ValueError, TypeError) as exc:
                raise ValueError(f"deviation_card={deviation_card!r} gives no valid ship magnetism: {exc}"
                                 ) from exc
        # sensors and heading
        magnetometer_ = (compass.Magnetometer(noise=0.05e-6) if magnetometer is None else
                         _instance("magnetometer", magnetometer, compass.Magnetometer,
                                   "a compass.Magnetometer"))
        inclinometer_ = (compass.Inclinometer(roll_noise=math.radians(0.1), pitch_noise=math.radians(0.1))
                         if inclinometer is None else
                         _instance("inclinometer", inclinometer, compass.Inclinometer,
                                   "a compass.Inclinometer"))
        _check_range(magnetometer_, magnetism_, field_)
        mode = _choice("heading_mode", heading_mode, HEADING_MODES)
        if mode == "calibrated":
            if calibration is None:
                raise ValueError('heading_mode="calibrated" needs calibration=<compass.ShipMagnetism>, the '
                                 "estimated magnetism to remove; got calibration=None")
            _instance("calibration", calibration, compass.ShipMagnetism, "a compass.ShipMagnetism")
        elif calibration is not None:
            raise ValueError(f'calibration is used only with heading_mode="calibrated", got heading_mode='
                             f"{mode!r} and calibration={calibration!r}")
        # sea
        sea = (DEFAULT_SEA_STATE
               if sea_state is None else
               _instance("sea_state", sea_state, plant.SeaState, "a plant.SeaState"))
        # time
        dt_ = _real("dt", dt, positive=True)
        if dt_ < MIN_DT:
            raise ValueError(f"dt must be at least {MIN_DT:g} s (a control period; the compass-"
                             f"differentiated rate of turn divides by it), got {dt!r}")
        if dt_ > 10.0:
            raise ValueError(f"dt must be at most 10 s (a control period, not a voyage), got {dt!r}")
        steps = _episode_steps(dt_, episode_duration, episode_steps, max_episode_steps)
        # scenario, cost, rate
        scenario_ = (Scenario() if scenario is None else
                     _instance("scenario", scenario, Scenario, "an envs.Scenario"))
        weight_ = _real("weight", weight, nonnegative=True)
        if weight_ > MAX_WEIGHT:
            raise ValueError(f"weight must be at most {MAX_WEIGHT:g} (lambda, the rudder's weight against "
                             f"the course error's), got {weight!r}")
        rate = _choice("rate_source", rate_source, RATE_SOURCES)
        gyro_ = RateGyro() if gyro is None else _instance("gyro", gyro, RateGyro, "an envs.RateGyro")
        if randomise is None or randomise is False:
            rand = Randomisation()
        elif randomise is True:
            rand = Randomisation.default()
        else:
            rand = _instance("randomise", randomise, Randomisation, "an envs.Randomisation, True or None")
        if isinstance(wave_components, bool) or not isinstance(wave_components, Integral) \
                or not 1 <= wave_components <= 256:
            raise ValueError(f"wave_components must be an int in [1, 256], got {wave_components!r}")
        # the course change's reference, bound to this ship (its rate and radius checked against its rudder)
        turn_ = None if turn is None else _instance("turn", turn, TurnReference,
                                                    "None or an envs.TurnReference").for_ship(ship_)
        schedule = () if course_schedule is None else check_schedule(course_schedule)
        config = cls(ship=ship_, field=field_, magnetism=magnetism_, deviation_card=card,
                     magnetometer=magnetometer_, inclinometer=inclinometer_, heading_mode=mode,
                     calibration=calibration, sea_state=sea, dt=dt_, episode_steps=steps,
                     scenario=scenario_, weight=weight_, rate_source=rate, gyro=gyro_, randomise=rand,
                     wave_components=int(wave_components), turn=turn_, course_schedule=schedule)
        if rand.randomises_sea:
            # Each reset builds a SeaState from the drawn values: refuse, now, a box whose steepest corner
            # (the largest Hs with the shortest Tp) breaks (plant.SeaState would refuse it mid-run).
            heights, periods = rand.significant_wave_height, rand.peak_period
            hs = sea.significant_height if heights is None else heights[1]
            tp = sea.peak_period if periods is None else periods[0]
            wavelength = plant.waves.GRAVITY * tp**2 / (2.0 * math.pi)
            if hs > plant.waves.MAX_STEEPNESS * wavelength:
                raise ValueError(f"randomise draws seas of Hs up to {hs:g} m with Tp down to {tp:g} s, "
                                 "steeper than breaking (Hs must be at most 1/7 of g Tp^2 / (2 pi) = "
                                 f"{wavelength:.4g} m): narrow randomise.significant_wave_height or "
                                 "randomise.peak_period")
        if rand.randomises_deviation:
            # Each reset rebuilds the magnetism from coefficients drawn in this box: refuse, now, a box
            # whose corners are cards that are no compass (from_coefficients would refuse them mid-run).
            nominal = np.array(config.nominal_coefficients)
            for signs in itertools.product((-1.0, 1.0), repeat=5):
                corner = nominal + rand.deviation * np.array(signs)
                if not compass.magnetism.usable_card(*corner):
                    raise ValueError(f"randomise.deviation={rand.deviation!r} rad moves the coefficients "
                                     "A..E to cards that are no compass (e.g. "
                                     f"{np.round(np.degrees(corner), 1)} deg): give a smaller deviation")
        return config

