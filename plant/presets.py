"""Published ships as ready-made :class:`~plant.Ship` presets, with their sources.

Steering parameters are quoted from their sources; where a hull or roll number is not
published with the steering model it is an *engineering estimate*, marked as such here
with the rule it comes from. The roll period estimates use T_phi = 2 pi k_xx / sqrt(g GM)
with k_xx = 0.4 B (Lloyd, Seakeeping (1989), ch. 9); damping ratios are typical values
with bilge keels at speed (Himeno 1981: zeta 0.05 to 0.1); pitch periods follow
T_theta ~ 2 pi sqrt(2 d / g) (heave/pitch period of a ship with added mass about equal
to its mass; Lloyd 1989, ch. 7), pitch damping 0.4.

Roll damping is linear plus quadratic in the roll rate (plant.motions), quoted per preset as the
linear damping ratio zeta_phi and the equivalent damping ratio at 10 deg of roll, from which
the quadratic coefficient follows (plant.quadratic_roll_damping). These are engineering
estimates inside the ranges that Ikeda's component method gives for ships with bilge keels at
speed (Ikeda, Himeno & Tanaka, "A prediction method for ship roll damping", Univ. Osaka
Prefecture report 00405 (1978); Himeno, "Prediction of ship roll damping - state of the art",
Univ. of Michigan report 239 (1981): equivalent ratios 0.05 to 0.15 at 10 deg, of which the
lift of the hull at forward speed makes a linear part of a few hundredths, eddies and bilge
keels the quadratic rest). What would confirm them: a roll decay test of the ship (the
extinction curve gives both parts: plant.ShipMotions.roll_decrement), or an Ikeda component
calculation from the hull's lines (ITTC Recommended Procedure 7.5-02-07-04.5 (2011)).

Sources
-------
- Mariner class cargo ship: M. S. Chislett and J. Stroem-Tejsen (1965), "Planar motion
  mechanism tests and full-scale steering and manoeuvring predictions for a Mariner class
  vessel", Hy-5, Hydro- og Aerodynamisk Laboratorium, Lyngby; Nomoto constants
  K = 0.185 1/s, T1 = 118 s, T2 = 7.8 s, T3 = 18.5 s (first order T = T1 + T2 - T3 =
  107.3 s) at U = 7.7175 m/s (15 kn), L = 160.93 m, as in Fossen's MSS toolbox
  (ExNomoto.m, mariner.m) and Handbook of Marine Craft Hydrodynamics and Motion Control
  (2011), ch. 7. From mariner.m: m' = 798e-5 (so V = m' L^3 / 2 = 16 630 m^3) and
  Y'_delta = 278e-5. Beam 23.17 m and draught 8.23 m are the Mariner's published main
  particulars (Chislett & Stroem-Tejsen 1965).
  Steering characteristic (the full-rudder behaviour): n3 = 1.866e4 s^2, n5 = 1.788e8 s^4, fitted
  to the spiral of the nonlinear model of the same tests (MSS mariner.m, surge, sway and yaw with
  its third-order hydrodynamic derivatives; benchmarks/steering_characteristics.py). That ship
  loses 22 % of its speed in a 35 deg turn, the Nomoto model none: the fit aims at the geometric
  mean of the rate and the diameter, so both come out high by the same factor (rate 3 % high at
  2 to 10 deg, 8 % at 20, 20 % at 35; tactical diameter 7.5 L against mariner.m's 6.5 L, which
  is above IMO's 5 L: the model of the source says so). The linearisation at straight running is
  unchanged.
- Frigate: J. van Amerongen (1982), "Adaptive steering of ships", PhD thesis, Delft, as
  in MSS frigate.m: L = 100 m, Norrbin n1 = 1 and (U m/s: K 1/s, T s, n3 s^2/deg^2)
  6: 0.08, 20, 0.4;  9: 0.18, 27, 0.6;  12: 0.23, 21, 0.3; rudder 30 deg, 10 deg/s,
  time constant 1 s.
- Zeefakkel (small vessel, 45 m, beam 8 m): van Amerongen (1982) as in MSS zeefakkel.m:
  n3 = 0.4 s^2/deg^2, (U, K, T) = (5.0 m/s, 0.50 1/s, 31 s); rudder 30 deg, 10 deg/s, time
  constant 1 s.
- Units of van Amerongen's n3: MSS states no unit. They are read as per (deg/s)^2, i.e. the
  model written with r in deg/s (K and T are the same in either unit), so n3 [s^2] = n3 (180 /
  pi)^2. Read per (rad/s)^2 the cubic term would change the rate of turn by under 1 % at the
  rates these ships reach (nothing to identify a speed-dependent coefficient from), and the
  zeefakkel would turn in 0.87 L, far tighter than any ship; per (deg/s)^2 her tactical diameter
  at 30 deg is 4.1 L, and the non-dimensional n3' = n3 (U / L)^2 = 5 to 16 of all four ships is
  of the order of the Mariner's 43. The frigates' tactical diameters at 30 deg come out 5.1 to
  5.7 L: above the 5 L of IMO's standard (MSC.137(76)), which is not written for warships (SOLAS
  regulation I/3 leaves ships of war out of IMO's instruments); this is what the source's model
  gives.
- Oil tanker (directionally unstable): K = -0.019 1/s, T1 = -124.1 s, T2 = 16.4 s,
  T3 = 46.0 s from Fossen's MSS toolbox ExNomoto.m (the tanker of the Handbook's Nomoto
  example, after Astrom & Kallstrom (1976), "Identification of ship steering dynamics",
  Automatica 12). Its length 350 m and speed 8.1 m/s are typical of a fully loaded VLCC and
  are not taken from a source that states them with these steering constants: Fossen's
  Handbook (2011), ch. 7, table of Nomoto constants, is where to confirm them.
  Steering characteristic: n2 = -179.6 s (Bech's abs(r) r term, with the sign of T1 T2), an
  engineering estimate from another tanker's nonlinear model: the Esso 190 000 dwt tanker of
  W. B. van Berlekom and T. A. Goddard (1972), "Maneuvering of large tankers", Trans. SNAME 80
  (MSS tanker.m, deep water), its spiral in non-dimensional form (r L / U against the rudder)
  fitted from 3 to 35 deg with the speed loss in the turn split as for the Mariner
  (benchmarks/steering_characteristics.py; a cubic and a quintic term fit to zero). Below 3 deg
  the preset's own linearisation decides: its spiral loop spans +-4.2 deg of rudder, tanker.m's
  +-0.4 deg (tanker.m's ship is far less unstable at straight running, K' = K L / U about -4
  against the preset's -0.82). Tactical diameter at 35 deg 4.2 L (tanker.m's ship: 3.8 L in
  steady turn at its 10 deg rudder limit, 2.1 L at 35 deg with two thirds of its speed lost).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path

from .gear import SteeringGear
from .motions import ShipMotions, quadratic_roll_damping
from .nomoto import NomotoFirstOrder, NomotoSecondOrder
from .ship import Ship

_TEN_DEG = math.radians(10.0)


def _roll_damping(linear: float, at_ten_degrees: float) -> dict[str, float]:
    """ShipMotions' roll damping keywords from the linear ratio and the equivalent ratio at 10 deg."""
    return {"roll_damping": linear,
            "roll_damping_quadratic": quadratic_roll_damping(at_ten_degrees, linear, _TEN_DEG)}


# ---------------------------------------------------------------- Mariner
_MARINER_L = 160.93
_MARINER_U = 7.7175
_MARINER_VOLUME = 798e-5 * _MARINER_L**3 / 2.0  # m' = m / (rho L^3 / 2), mariner.m
# The characteristic fitted to mariner.m's spiral (benchmarks/steering_characteristics.py --fit):
_MARINER_N3 = 1.866e4  # s^2
_MARINER_N5 = 1.788e8  # s^4


def _mariner_motions() -> ShipMotions:
    gm = 1.5  # estimate: typical loaded general cargo ship (GM 1 to 2 m)
    return ShipMotions(
        roll_period=ShipMotions.roll_period_estimate(23.17, gm),  # 15.2 s, estimate
        # estimate: lift at Fn 0.19 and friction linear, bilge keels and eddies 0.05 more at 10 deg
        **_roll_damping(0.05, 0.10),
        pitch_period=2.0 * math.pi * math.sqrt(2.0 * 8.23 / 9.81),  # 8.1 s, estimate
        pitch_damping=0.4,
        beam=23.17,
        draught=8.23,
        displacement=_MARINER_VOLUME,
        metacentric_height=gm,
        centre_of_gravity=9.0,  # estimate: KG about 0.65 of the depth (13.7 m)
        rudder_force_coefficient=278e-5,  # Y'_delta, mariner.m
    )


def mariner() -> Ship:
    """Mariner class cargo ship, second-order Nomoto (Chislett & Stroem-Tejsen 1965).

    Returns
    -------
    Ship
        K = 0.185 1/s, T1 = 118 s, T2 = 7.8 s, T3 = 18.5 s, the characteristic n3 = 1.866e4 s^2,
        n5 = 1.788e8 s^4 (fitted to mariner.m); L = 160.93 m, U = 7.7175 m/s (15 kn);
        the default steering gear; roll period 15.2 s (estimate), named "mariner".
    """
    return Ship(NomotoSecondOrder(K=0.185, T1=118.0, T2=7.8, T3=18.5, n3=_MARINER_N3, n5=_MARINER_N5),
                SteeringGear(), _mariner_motions(), _MARINER_L, _MARINER_U, "mariner")


def mariner_first_order() -> Ship:
    """Mariner class cargo ship, first-order Nomoto T = T1 + T2 - T3 = 107.3 s.

    Returns
    -------
    Ship
        K = 0.185 1/s, T = 107.3 s, the characteristic of :func:`mariner` and the hull, speed and
        gear of :func:`mariner`, named
        "mariner-first-order".
    """
    return Ship(NomotoFirstOrder(K=0.185, T=107.3, n3=_MARINER_N3, n5=_MARINER_N5), SteeringGear(),
                _mariner_motions(), _MARINER_L, _MARINER_U, "mariner-first-order")


# ---------------------------------------------------------------- frigate
_PER_DEG2 = (180.0 / math.pi) ** 2
"""van Amerongen's n3, per (deg/s)^2, in SI (per (rad/s)^2): see the module's sources."""
_FRIGATE = {6.0: (0.08, 20.0, 0.4), 9.0: (0.18, 27.0, 0.6), 12.0: (0.23, 21.0, 0.3)}
_VAN_AMERONGEN_GEAR = SteeringGear(rudder_limit=math.radians(30.0), rate_limit=math.radians(10.0),
                                   time_constant=1.0)


def _frigate_motions() -> ShipMotions:
    # Hull not published with the steering model: estimates for a 100 m frigate
    # (beam 12 m, draught 4 m, block coefficient 0.48, GM 1.0 m, KG 5.5 m).
    b, d, gm = 12.0, 4.0, 1.0
    return ShipMotions(
        roll_period=ShipMotions.roll_period_estimate(b, gm),  # 9.6 s
        # estimate: a fast slender hull's lift (Fn 0.2 to 0.38) and large bilge keels
        **_roll_damping(0.06, 0.12),
        pitch_period=2.0 * math.pi * math.sqrt(2.0 * d / 9.81),
        pitch_damping=0.4,
        beam=b, draught=d, displacement=0.48 * 100.0 * b * d, metacentric_height=gm,
        centre_of_gravity=5.5,
        rudder_force_coefficient=_rudder_force_estimate(100.0, b, d),
    )


def _rudder_force_estimate(length: float, beam: float, draught: float) -> float:
    """Y'_delta from the rule-of-thumb rudder area and an effective lift slope (estimate).

    Area A_R = (L d / 100)(1 + 25 (B/L)^2) (Det Norske Veritas' minimum rudder area rule);
    lift slope including the propeller race 3.0 per rad; Y'_delta = C_L_alpha A_R / L^2.
    For the Mariner this gives 0.0023 against the measured 0.00278.
    """
    area = length * draught / 100.0 * (1.0 + 25.0 * (beam / length) ** 2)
    return 3.0 * area / length**2


def frigate(speed: float = 9.0) -> Ship:
    """Frigate of van Amerongen (1982), Norrbin model at 6, 9 or 12 m/s.

    Parameters
    ----------
    speed : float, optional
        U, m/s: one of the published points 6, 9 (default) or 12.

    Returns
    -------
    Ship
        L = 100 m, the Norrbin model of that speed (K 1/s, T s, n3 in s^2 from the source's
        s^2/deg^2: see the module's sources), a gear of 30 deg, 10 deg/s and 1 s lag; named
        "frigate-6", "frigate-9" or
        "frigate-12".

    Raises
    ------
    ValueError
        ``speed`` not one of the published points.
    """
    if speed not in _FRIGATE:
        raise ValueError(f"speed must be one of {sorted(_FRIGATE)} m/s (the published points), got {speed!r}")
    k, t, n3 = _FRIGATE[speed]
    return Ship(NomotoFirstOrder(K=k, T=t, n1=1.0, n3=n3 * _PER_DEG2), _VAN_AMERONGEN_GEAR,
                _frigate_motions(), 100.0, speed, f"frigate-{speed:g}")


# ---------------------------------------------------------------- small vessel
def zeefakkel() -> Ship:
    """Zeefakkel, 45 m survey vessel (van Amerongen 1982), Norrbin model at 5 m/s.

    The steering model and the length and beam are published (van Amerongen 1982, as in the MSS
    toolbox's zeefakkel.m, which calls the ship a recreational craft; the thesis is where to confirm
    her type); the hull's roll data are estimates, checked against what ships of her size give:

    - roll period 7.2 s from GM 0.8 m (estimate) and k_xx = 0.4 B. For small ships the IMO rolling
      period test (IMO Res. A.749(18), Code on Intact Stability (1993), annex 3, ships up to 70 m:
      GM = (f B / T)^2, f = 0.73 to 0.88 +- 0.05 for coasters and fishing vessels) implies
      k_xx = 0.36 to 0.44 B, i.e. 6.6 to 7.9 s at this GM; the weather criterion's formula
      (IMO 2008 IS Code, part A, 2.3.4) gives 7.6 s.
    - roll damping: linear 0.07, equivalent 0.12 at 10 deg. The simplified Ikeda method
      (Y. Kawahara, K. Maekawa and Y. Ikeda (2011), "A simple prediction formula of roll damping of
      conventional cargo ships on the basis of Ikeda's method and its limitation", in Contemporary
      Ideas on Ship Stability and Capsizing in Waves, Springer, doi:10.1007/978-94-007-1482-3_26)
      with Ikeda's lift and forward-speed wave damping (ITTC Recommended Procedure 7.5-02-07-04.5
      (2011)), for L 45 m, B 8 m, d 2.5 m, C_B 0.5, midship coefficient 0.85 to 0.95, G 0.7 m
      above the waterline, omega 0.87 rad/s and 5 m/s, gives a linear part (waves, lift, friction)
      of 0.057 to 0.081 and an equivalent ratio at 10 deg of 0.09 to 0.17 with bilge keels 0.25 to
      0.4 m deep over 25 to 35 % of the length (0.064 to 0.087 without). The 51.5 m naval vessel of
      M. Blanke and A. Christensen (1993), "Rudder-roll damping autopilot robustness to
      sway-yaw-roll couplings", 10th Ship Control Systems Symposium, Ottawa (its coefficients as
      adapted by T. Perez in the MSS toolbox's navalvessel.m: B 8.6 m, d 2.3 m, GM 1.1 m), has roll
      period 5.6 s, linear damping 0.082 at 5 m/s and 0.092 equivalent at 10 deg. The linear 0.07
      is the middle of these.
    - the roll slope factor is the weather criterion's r = 0.73 + 0.6 OG / d = 0.90.

    In Hs 2.5 m, Tp 8 s with the rudder amidships she rolls to about 23 deg, beyond the 20 deg the
    larger presets stay under: every roll period these data allow lies under the steep part of the
    sea (the wave slope's spectrum, omega^4 S, above half its peak from 0.94 to 1.78 omega_p), and of
    the damping they allow only the largest bilge keels bring her under 20 deg (docs/theory/seaway.md,
    "The zeefakkel's roll").

    Returns
    -------
    Ship
        K = 0.50 1/s, T = 31 s, n3 = 0.4 s^2/deg^2 = 1313 s^2; L = 45 m, U = 5 m/s; a gear of 30 deg,
        10 deg/s and
        1 s lag; roll period 7.2 s (estimate), named "zeefakkel".
    """
    b, d, gm = 8.0, 2.5, 0.8  # beam published (zeefakkel.m); draught and GM estimates
    motions = ShipMotions(
        roll_period=ShipMotions.roll_period_estimate(b, gm),  # 7.2 s
        # the simplified Ikeda method's linear part at Fn 0.24, and its equivalent ratio with bilge keels
        # of moderate size (see the docstring)
        **_roll_damping(0.07, 0.12),
        pitch_period=2.0 * math.pi * math.sqrt(2.0 * d / 9.81),
        pitch_damping=0.4,
        beam=b, draught=d, displacement=0.5 * 45.0 * b * d, metacentric_height=gm, centre_of_gravity=3.2,
        rudder_force_coefficient=_rudder_force_estimate(45.0, b, d),
    )
    return Ship(NomotoFirstOrder(K=0.50, T=31.0, n1=1.0, n3=0.4 * _PER_DEG2), _VAN_AMERONGEN_GEAR, motions,
                45.0, 5.0, "zeefakkel")


# ---------------------------------------------------------------- unstable tanker
def tanker() -> Ship:
    """Fully loaded oil tanker, directionally unstable second-order Nomoto (T1 < 0).

    Returns
    -------
    Ship
        K = -0.019 1/s, T1 = -124.1 s, T2 = 16.4 s, T3 = 46.0 s, the characteristic n2 = -179.6 s
        (an estimate, see the module's sources); L = 350 m, U = 8.1 m/s (typical
        values, see the module's sources); the default gear; roll period 19.7 s (estimate),
        named "tanker".
    """
    # Hull: estimates for a 350 m VLCC (beam 55 m, draught 20 m, block 0.83, GM 5 m, KG 16 m).
    l_, b, d, gm = 350.0, 55.0, 20.0, 5.0
    motions = ShipMotions(
        roll_period=ShipMotions.roll_period_estimate(b, gm),  # 19.7 s
        # estimate: a full, slow hull (Fn 0.14, little lift) with small bilge keels
        **_roll_damping(0.03, 0.07),
        pitch_period=2.0 * math.pi * math.sqrt(2.0 * d / 9.81),
        pitch_damping=0.4,
        beam=b, draught=d, displacement=0.83 * l_ * b * d, metacentric_height=gm, centre_of_gravity=16.0,
        rudder_force_coefficient=_rudder_force_estimate(l_, b, d),
    )
    # the characteristic fitted to tanker.m's spiral, non-dimensional (benchmarks/steering_characteristics.py)
    steering = NomotoSecondOrder(K=-0.019, T1=-124.1, T2=16.4, T3=46.0, n2=-179.6)
    return Ship(steering, SteeringGear(), motions, l_, 8.1, "tanker")


_PRESETS: dict[str, Callable[[], Ship]] = {
    "mariner": mariner,
    "mariner-first-order": mariner_first_order,
    "frigate-6": lambda: frigate(6.0),
    "frigate-9": lambda: frigate(9.0),
    "frigate-12": lambda: frigate(12.0),
    "zeefakkel": zeefakkel,
    "tanker": tanker,
}


def names() -> list[str]:
    """Names of the presets, for :func:`get`.

    Returns
    -------
    list of str
        "mariner", "mariner-first-order", "frigate-6", "frigate-9", "frigate-12", "zeefakkel",
        "tanker".
    """
    return list(_PRESETS)


def get(name: str) -> Ship:
    """The preset ship called ``name``.

    Parameters
    ----------
    name : str
        One of :func:`names`, in any case.

    Returns
    -------
    Ship
        A new Ship of that preset (SI units).

    Raises
    ------
    ValueError
        An unknown name; the message lists the known ones.
    """
    if not isinstance(name, str) or name.lower() not in _PRESETS:
        raise ValueError(f"unknown ship preset {name!r}; known presets: {', '.join(_PRESETS)}")
    return _PRESETS[name.lower()]()  # "Mariner" and "MARINER" are the mariner


def as_ship(value: object, name: str = "ship") -> Ship:
    """A plant.Ship from a Ship, a preset name, or the path of a ship file.

    Parameters
    ----------
    value : plant.Ship, str or os.PathLike
        A Ship is returned as it is; a str that is a preset name (``plant.names()``)
        gives that preset; any other str or path is read as a ship file.
    name : str, optional
        The argument's name in error messages.

    Returns
    -------
    plant.Ship
        ``value`` itself, the named preset, or the ship the file describes (SI units).

    Raises
    ------
    ValueError
        A str that is neither a preset nor a readable ship file; errors of the file.
    TypeError
        Any other kind of value.
    """
    if isinstance(value, Ship):
        return value
    if isinstance(value, str) and value in names():
        return get(value)
    if isinstance(value, str | os.PathLike):
        p = Path(value)
        if not p.exists() and p.suffix.lower() != ".toml":
            raise ValueError(f"{name} must be a plant.Ship, a preset name "
                             f"({', '.join(names())}) or the "
                             f"path of a ship file (.toml), got {str(value)!r}")
        return Ship.from_toml(p)
    raise TypeError(f"{name} must be a plant.Ship, a preset name or the path of a ship file, got "
                    f"{value!r} of type {type(value).__name__}")
