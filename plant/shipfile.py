"""The ship file: one :class:`plant.Ship` in TOML, its units in the key names.

A ship file holds exactly the fields of plant.Ship: the top-level keys ``name``, ``length_m``,
``speed_m_s`` and ``notes``, and one table for each part, ``[steering]`` (its ``model``, then
the parameters of that Nomoto model), ``[gear]`` (plant.SteeringGear) and ``[motions]``
(plant.ShipMotions: roll and pitch, and the hull numbers the roll model needs)::

    name = "mariner"
    length_m = 160.93
    speed_m_s = 7.7175
    notes = "Chislett & Stroem-Tejsen (1965) ..."

    [steering]
    model = "second-order"      # "first-order", "norrbin" or "second-order"
    K_per_s = 0.185
    T1_s = 118.0
    T2_s = 7.8
    T3_s = 18.5

    [gear]
    rudder_limit_deg = 35.0
    rate_limit_deg_s = 2.3214285714285716
    time_constant_s = 0.0

    [motions]
    roll_period_s = 15.19...
    ...

The mapping is built from ``dataclasses.fields`` of the classes, so every field of a plant.Ship
is in the file; :data:`KEYS` gives each field its key (the field's name and its unit) and the
conversion at this edge: angles are in degrees here (keys ending ``_deg``, ``_deg_s``) and in
radians everywhere else. A field without an entry in :data:`KEYS` cannot be written (a
KeyError naming it), so a new field is never dropped silently. Degree values are written with
the fewest digits that convert back to the same radians.

Reading checks every key: an unknown key (a misspelt one, say) is refused, a missing required
key is named, a value of the wrong type is refused, and the dataclasses' own checks give the
allowed range; every message names the file, the table and the key. Read with tomllib
(the standard library), written with tomli-w.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from collections.abc import Mapping
from typing import Any

from .atomic import atomic_open
from .gear import SteeringGear
from .motions import ShipMotions
from .nomoto import NomotoFirstOrder, NomotoSecondOrder

SI = "si"
DEGREES = "deg"
TEXT = "text"

KEYS: dict[str, tuple[str, str]] = {
    # plant.Ship
    "name": ("name", TEXT),
    "notes": ("notes", TEXT),
    "length": ("length_m", SI),
    "speed": ("speed_m_s", SI),
    # Nomoto models
    "K": ("K_per_s", SI),
    "T": ("T_s", SI),
    "T1": ("T1_s", SI),
    "T2": ("T2_s", SI),
    "T3": ("T3_s", SI),
    "n1": ("n1", SI),
    "n3": ("n3_s2", SI),
    "n5": ("n5_s4", SI),
    "n2": ("n2_s", SI),
    # plant.SteeringGear
    "rudder_limit": ("rudder_limit_deg", DEGREES),
    "rate_limit": ("rate_limit_deg_s", DEGREES),
    "time_constant": ("time_constant_s", SI),
    # plant.ShipMotions
    "roll_period": ("roll_period_s", SI),
    "roll_damping": ("roll_damping", SI),
    "pitch_period": ("pitch_period_s", SI),
    "pitch_damping": ("pitch_damping", SI),
    "beam": ("beam_m", SI),
    "draught": ("draught_m", SI),
    "displacement": ("displacement_m3", SI),
    "metacentric_height": ("metacentric_height_m", SI),
    "centre_of_gravity": ("centre_of_gravity_m", SI),
    "rudder_force_coefficient": ("rudder_force_coefficient_per_rad", SI),
    "roll_slope_factor": ("roll_slope_factor", SI),
    "roll_damping_quadratic": ("roll_damping_quadratic_per_rad", SI),
}
"""Field name -> (key in the file, how its value is written: SI as is, DEGREES from rad, TEXT)."""

STEERING_MODELS: dict[str, type] = {
    "first-order": NomotoFirstOrder,
    "norrbin": NomotoFirstOrder,
    "second-order": NomotoSecondOrder,
}
"""The ``[steering] model`` values and the class each reads into ("norrbin": first order with n3)."""

TABLES: dict[str, type | None] = {"steering": None, "gear": SteeringGear, "motions": ShipMotions}
"""Ship fields written as tables, and their class (steering: by its ``model`` key)."""

HEADER = """\
# lubberline ship file: one plant.Ship (plant.Ship.from_toml reads it; every command's SHIP takes it).
# Units are in the key names (_m, _m_s, _s, _per_s, _s2, _m3, _per_rad); angles in degrees (_deg,
# _deg_s). [steering] model is "first-order", "norrbin" (first order with n1, n3_s2, n2_s, n5_s4)
# or "second-order" (n2_s, n3_s2, n5_s4 optional). Unknown keys are refused. Key table:
# docs/theory/identification.md.
"""


def key_of(field_name: str) -> str:
    """The file's key for a dataclass field (KeyError naming the field if it has none)."""
    try:
        return KEYS[field_name][0]
    except KeyError:
        raise KeyError(f"the ship file has no key for the field {field_name!r}: add it to "
                       "plant.shipfile.KEYS "
                       "with its unit") from None


def _model_name(steering: NomotoFirstOrder | NomotoSecondOrder) -> str:
    if isinstance(steering, NomotoSecondOrder):
        return "second-order"
    return "first-order" if steering.is_linear and steering.n1 == 1.0 else "norrbin"


def _degrees(value: float) -> float:
    """Degrees with the fewest significant digits that convert back to exactly ``value`` rad."""
    if not math.isfinite(value):
        return value
    deg = math.degrees(value)
    for digits in range(1, 18):
        candidate = float(f"{deg:.{digits}g}")
        if math.radians(candidate) == value:
            return candidate
    return deg


def _table(obj: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        key, kind = KEYS.get(f.name, (None, None))
        if key is None:
            key_of(f.name)  # raises, naming the field
        value = getattr(obj, f.name)
        if value is None:
            continue  # TOML has no null: an optional field left to its default
        out[key] = _degrees(value) if kind == DEGREES else value
    return out


def ship_document(ship: Any) -> dict[str, Any]:
    """The ship as the nested dict the file holds (keys with units, angles in degrees).

    Parameters
    ----------
    ship : plant.Ship

    Returns
    -------
    dict
    """
    if not dataclasses.is_dataclass(ship) or isinstance(ship, type) or not set(TABLES) <= {
            f.name for f in dataclasses.fields(ship)}:
        raise TypeError(f"ship must be a plant.Ship, got {type(ship).__name__}")
    doc: dict[str, Any] = {}
    tables: dict[str, Any] = {}
    for f in dataclasses.fields(ship):
        value = getattr(ship, f.name)
        if f.name in TABLES:
            table = _table(value)
            if f.name == "steering":
                model = _model_name(value)
                if model == "first-order":  # n1 = 1, n3 = 0: the defaults, left out
                    table = {k: v for k, v in table.items() if k not in (key_of("n1"), key_of("n3"))}
                # a linear characteristic's zero coefficients: the defaults, left out
                zeros = (key_of("n2"), key_of("n3"), key_of("n5"))
                table = {k: v for k, v in table.items() if k not in zeros or v != 0.0}
                table = {"model": model, **table}
            tables[f.name] = table
        else:
            key, kind = KEYS.get(f.name, (None, None))
            if key is None:
                key_of(f.name)
            doc[key] = _degrees(value) if kind == DEGREES else value
    # the name first, then the other scalars; tables last (TOML puts them after the top-level keys)
    doc = {k: doc[k] for k in sorted(doc, key=lambda k: k != key_of("name"))}
    doc.update(tables)
    return doc


def write_ship(ship: Any, path: str | os.PathLike[str] | None = None) -> str:
    """The ship file's text for ``ship``; written to ``path`` when given.

    Parameters
    ----------
    ship : plant.Ship
    path : str or os.PathLike, optional

    Returns
    -------
    str
    """
    import tomli_w

    text = HEADER + "\n" + tomli_w.dumps(ship_document(ship), multiline_strings=True)
    if path is not None:
        try:
            with atomic_open(path, "w", encoding="utf-8") as fh:  # the old file stays whole on any error
                fh.write(text)
        except OSError as exc:
            raise ValueError(f"cannot write the ship file {str(path)!r}: {exc.strerror or exc}") from None
    return text


# ============================================================================ reading
def _where(path: str, table: str | None, key: str) -> str:
    return f"{path}: {table + '.' if table else ''}{key}"


def _number(path: str, table: str | None, key: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{_where(path, table, key)} must be a number, got {value!r}")
    return float(value)


def _read_fields(path: str, table: str | None, cls: type, data: Mapping[str, Any],
                 skip: tuple[str, ...] = ()) -> dict[str, Any]:
    """Field values (SI) for ``cls`` from a table: unknown keys refused, required keys checked."""
    fields = [f for f in dataclasses.fields(cls) if f.name not in skip and f.init]
    by_key = {key_of(f.name): f for f in fields}
    unknown = [k for k in data if k not in by_key]
    if unknown:
        raise ValueError(f"{path}: unknown key {unknown[0]!r} in "
                         f"{'[' + table + ']' if table else 'the top level'}"
                         f"; allowed keys: {', '.join(by_key)}")
    values: dict[str, Any] = {}
    for key, f in by_key.items():
        if key not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ValueError(f"{path}: {'[' + table + '] ' if table else ''}is missing the key {key!r}")
            continue
        raw = data[key]
        kind = KEYS[f.name][1]
        if kind == TEXT:
            if not isinstance(raw, str):
                raise ValueError(f"{_where(path, table, key)} must be a string, got {raw!r}")
            values[f.name] = raw
        else:
            v = _number(path, table, key, raw)
            values[f.name] = math.radians(v) if kind == DEGREES else v
    return values


def _build(path: str, table: str | None, cls: type, values: dict[str, Any], raw: Mapping[str, Any]) -> Any:
    """cls(**values), its check's message rewritten to name the file and the key."""
    try:
        return cls(**values)
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        for name in values:
            if msg.startswith(name + " ") or msg.startswith(name + ":"):
                key = key_of(name)
                unit = " (the message in SI units, rad)" if KEYS[name][1] == DEGREES else ""
                raise ValueError(f"{_where(path, table, key)} = {raw.get(key)!r} is not allowed: "
                                 f"{msg}{unit}") from None
        for part_name, part in values.items():  # a check of the whole ship on a part's field
            if dataclasses.is_dataclass(part) and part_name in TABLES:
                for f in dataclasses.fields(part):
                    if msg.startswith(f.name + " ") and f.name in KEYS:
                        value = getattr(part, f.name)
                        value = _degrees(value) if KEYS[f.name][1] == DEGREES else value
                        raise ValueError(f"{_where(path, part_name, key_of(f.name))} = {value!r} is not "
                                         f"allowed: {msg}") from None
        raise ValueError(f"{path}: {'[' + table + '] ' if table else ''}{msg}") from None


def read_ship(path: str | os.PathLike[str], ship_class: type) -> Any:
    """Read and check a ship file (the module docstring: the format); ``plant.Ship.from_toml``.

    Parameters
    ----------
    path : str or os.PathLike
    ship_class : type
        The class built, plant.Ship (``Ship.from_toml`` passes itself).

    Returns
    -------
    plant.Ship

    Raises
    ------
    ValueError
        Naming the file and the key: unreadable or not TOML, unknown or missing keys, values of
        the wrong type or out of range.
    """
    if not isinstance(path, str | os.PathLike):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    label = str(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        raise ValueError(f"cannot read the ship file {label!r}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{label}: not a valid TOML file: {exc}") from None
    except UnicodeDecodeError:
        raise ValueError(f"{label}: not a UTF-8 text (TOML) file") from None
    return ship_from_document(data, ship_class, label)


def ship_from_document(data: Mapping[str, Any], ship_class: type, label: str = "<ship document>") -> Any:
    """The plant.Ship a parsed ship file describes (see :func:`read_ship`).

    Parameters
    ----------
    data : mapping
        The parsed TOML.
    ship_class : type
        The class built, plant.Ship.
    label : str, optional
        Names the source in messages.

    Returns
    -------
    plant.Ship
    """
    top = {k: v for k, v in data.items() if k not in TABLES}
    parts: dict[str, Any] = {}
    for name, cls in TABLES.items():
        if name not in data:
            raise ValueError(f"{label}: the table [{name}] is missing")
        table = data[name]
        if not isinstance(table, Mapping):
            raise ValueError(f"{label}: {name} must be a table [{name}], got {table!r}")
        if cls is None:  # steering: the class from its model key
            model = table.get("model")
            if model not in STEERING_MODELS:
                raise ValueError(f"{label}: steering.model must be one of {list(STEERING_MODELS)}, got "
                                 f"{model!r}")
            cls = STEERING_MODELS[model]
            body = {k: v for k, v in table.items() if k != "model"}
            values = _read_fields(label, name, cls, body)
            if model == "norrbin" and "n3" not in values:
                raise ValueError(f"{label}: [steering] model \"norrbin\" is missing the key 'n3_s2'")
        else:
            body = table
            values = _read_fields(label, name, cls, body)
        parts[name] = _build(label, name, cls, values, body)
    values = _read_fields(label, None, ship_class, top, skip=tuple(TABLES))
    return _build(label, None, ship_class, {**values, **parts}, top)
