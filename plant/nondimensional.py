"""Non-dimensional Nomoto parameters: a model identified at one speed, used at another.

With the ship length L and speed U as the units of length and velocity (so L / U the unit of
time) the Nomoto parameters become

    K' = K L / U,   T' = T U / L   (and T1', T2', T3' alike),   n3' = n3 (U / L)^2

(Nomoto, Taguchi, Honda & Hirano, "On the steering qualities of ships", International
Shipbuilding Progress 4 (1957); Fossen, Handbook of Marine Craft Hydrodynamics and Motion
Control (2011), ch. 7; the Norrbin n3' follows from writing T r' + n1 r + n3 r^3 = K delta in
the time t U / L). The assumption that lets a model move between speeds is that these
non-dimensional numbers do not change with speed: the hull's and rudder's hydrodynamic forces
scale as U^2 (the manoeuvring derivatives are constant). That holds for a displacement ship in
deep water at moderate Froude numbers (below about 0.3) and the same loading and trim; it fails
in shallow water, for planing or semi-planing craft, when the propeller's slipstream over the
rudder changes (manoeuvres at low speed, a stopped engine), and for large changes of speed.
"""

from __future__ import annotations

import dataclasses

from ._checks import real_scalar
from .nomoto import NomotoFirstOrder, NomotoSecondOrder

_TIME_FIELDS = ("T", "T1", "T2", "T3")


def nondimensional(steering: NomotoFirstOrder | NomotoSecondOrder, length: float,
                   speed: float) -> dict[str, float]:
    """The model's non-dimensional parameters K', T' (or T1', T2', T3'), n1 and n3'.

    Parameters
    ----------
    steering : NomotoFirstOrder or NomotoSecondOrder
        The model at speed ``speed``.
    length : float
        Ship length L, m (> 0).
    speed : float
        Speed U at which the model holds, m/s (> 0).

    Returns
    -------
    dict of str to float
        Keys "K'", "T'" (or "T1'", "T2'", "T3'"), and for first order "n1" and "n3'"; all
        dimensionless.
    """
    if not isinstance(steering, NomotoFirstOrder | NomotoSecondOrder):
        raise TypeError(f"steering must be a NomotoFirstOrder or NomotoSecondOrder, got "
                        f"{type(steering).__name__}")
    length = real_scalar("length", length, positive=True)
    speed = real_scalar("speed", speed, positive=True)
    scale = length / speed
    out = {"K'": steering.K * scale}
    for f in dataclasses.fields(steering):
        if f.name in _TIME_FIELDS:
            out[f"{f.name}'"] = getattr(steering, f.name) / scale
    if isinstance(steering, NomotoFirstOrder):
        out["n1"] = steering.n1
        out["n3'"] = steering.n3 / scale**2
    return out


def at_speed(steering: NomotoFirstOrder | NomotoSecondOrder, length: float, speed: float,
             new_speed: float) -> NomotoFirstOrder | NomotoSecondOrder:
    """The model at ``new_speed``, its non-dimensional parameters held (see the module's assumption).

    Parameters
    ----------
    steering : NomotoFirstOrder or NomotoSecondOrder
        The model identified at ``speed``.
    length : float
        Ship length L, m (> 0).
    speed : float
        The speed of ``steering``, m/s (> 0).
    new_speed : float
        The speed wanted, m/s (> 0).

    Returns
    -------
    NomotoFirstOrder or NomotoSecondOrder
        K scaled by new_speed / speed, time constants by speed / new_speed, n3 by
        (speed / new_speed)^2.
    """
    nd = nondimensional(steering, length, speed)
    new_speed = real_scalar("new_speed", new_speed, positive=True)
    scale = length / new_speed
    values = {"K": nd["K'"] / scale}
    for name in _TIME_FIELDS:
        if f"{name}'" in nd:
            values[name] = nd[f"{name}'"] * scale
    if isinstance(steering, NomotoFirstOrder):
        values["n3"] = nd["n3'"] * scale**2
    return dataclasses.replace(steering, **values)
