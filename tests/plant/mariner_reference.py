"""The nonlinear Mariner class ship in surge, sway and yaw: a reference for the tests and benchmarks.

A translation of ``mariner.m`` of Fossen's MSS toolbox (github.com/cybergalactic/MSS,
CRAFT/SHIP/models/mariner.m; T. Lauvdal 1994, revised by T. I. Fossen) of the planar motion
mechanism model of M. S. Chislett and J. Stroem-Tejsen (1965), "Planar motion mechanism tests
and full-scale steering and manoeuvring predictions for a Mariner class vessel", Hy-5,
Hydro- og Aerodynamisk Laboratorium, Lyngby: nondimensional (prime system, L = 160.93 m)
hydrodynamic derivatives up to third order in u, v, r and the rudder angle, about
U0 = 7.7175 m/s (15 kn). Used only to check plant's presets against (never by the package).

Sign: mariner.m's own rudder angle turns the ship to port when positive (it negates the
command, ``delta_c = -ui``); here the rudder is given the package's way, positive to
starboard turning the ship to starboard (r > 0), and mariner.m's angle is its negative.
The steering gear of mariner.m (a 1 s lag, 5 deg/s, 40 deg) is :func:`gear_rate`.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.integrate
import scipy.optimize

L = 160.93
"""Length between perpendiculars, m."""
U0 = 7.7175
"""Approach speed, m/s."""
RUDDER_RATE = math.radians(5.0)
"""mariner.m's rudder rate limit, rad/s."""
RUDDER_LIMIT = math.radians(40.0)
"""mariner.m's rudder angle limit, rad."""

# mariner.m's parameters (prime system, 1e-5 units as published)
_M, _IZ, _XG = 798e-5, 39.2e-5, -0.023
_X = dict(udot=-42e-5, u=-184e-5, uu=-110e-5, uuu=-215e-5, vv=-899e-5, rr=18e-5, dd=-95e-5, udd=-190e-5,
          rv=798e-5, vd=93e-5, uvd=93e-5)
_Y = dict(vdot=-748e-5, rdot=-9.354e-5, v=-1160e-5, r=-499e-5, vvv=-8078e-5, vvr=15356e-5, vu=-1160e-5,
          ru=-499e-5, d=278e-5, ddd=-90e-5, ud=556e-5, uud=278e-5, vdd=-4e-5, vvd=1190e-5, c0=-4e-5,
          c0u=-8e-5, c0uu=-4e-5)
_N = dict(vdot=4.646e-5, rdot=-43.8e-5, v=-264e-5, r=-166e-5, vvv=1636e-5, vvr=-5483e-5, vu=-264e-5,
          ru=-166e-5, d=-139e-5, ddd=45e-5, ud=-278e-5, uud=-139e-5, vdd=13e-5, vvd=-489e-5, c0=3e-5,
          c0u=6e-5, c0uu=3e-5)
_M11 = _M - _X["udot"]
_M22 = _M - _Y["vdot"]
_M23 = _M * _XG - _Y["rdot"]
_M32 = _M * _XG - _N["vdot"]
_M33 = _IZ - _N["rdot"]
_DET = _M22 * _M33 - _M23 * _M32


def hull(u_pert: float, v: float, r: float, rudder: float) -> tuple[float, float, float, float]:
    """Accelerations (du, dv, dr) of mariner.m and the speed U, for the package's rudder sign.

    Parameters
    ----------
    u_pert, v, r : float
        Surge perturbation about U0 (m/s), sway velocity (m/s), yaw rate (rad/s, positive to
        starboard for the package's sign: mariner.m's r).
    rudder : float
        Rudder angle, rad, positive turning to starboard (mariner.m's delta is -rudder).

    Returns
    -------
    tuple of 4 floats
        u', v' (m/s^2), r' (rad/s^2), U (m/s).
    """
    big_u = math.sqrt((U0 + u_pert) ** 2 + v**2)
    u, vv, rr, d = u_pert / big_u, v / big_u, r * L / big_u, -rudder
    x = (_X["u"] * u + _X["uu"] * u**2 + _X["uuu"] * u**3 + _X["vv"] * vv**2 + _X["rr"] * rr**2
         + _X["rv"] * rr * vv + _X["dd"] * d**2 + _X["udd"] * u * d**2 + _X["vd"] * vv * d
         + _X["uvd"] * u * vv * d)

    def side(c: dict) -> float:
        return (c["v"] * vv + c["r"] * rr + c["vvv"] * vv**3 + c["vvr"] * vv**2 * rr + c["vu"] * vv * u
                + c["ru"] * rr * u + c["d"] * d + c["ddd"] * d**3 + c["ud"] * u * d + c["uud"] * u**2 * d
                + c["vdd"] * vv * d**2 + c["vvd"] * vv**2 * d + (c["c0"] + c["c0u"] * u + c["c0uu"] * u**2))

    y, n = side(_Y), side(_N)
    du = x * (big_u**2 / L) / _M11
    dv = -(-_M33 * y + _M23 * n) * (big_u**2 / L) / _DET
    dr = (-_M32 * y + _M22 * n) * (big_u**2 / L**2) / _DET
    return du, dv, dr, big_u


def derivatives(t: float, s: np.ndarray, rudder_command) -> list[float]:
    """Right-hand side of [u, v, r, x, y, psi, rudder] (mariner.m's states, the package's rudder sign).

    ``rudder_command`` is a function of time (rad); the gear is mariner.m's: lag 1 s, 5 deg/s, 40 deg.
    """
    u, v, r, _x, _y, psi, rudder = s
    du, dv, dr, _speed = hull(u, v, r, rudder)
    command = float(np.clip(rudder_command(t), -RUDDER_LIMIT, RUDDER_LIMIT))
    rate = float(np.clip(command - rudder, -RUDDER_RATE, RUDDER_RATE))
    north = math.cos(psi) * (U0 + u) - math.sin(psi) * v
    east = math.sin(psi) * (U0 + u) + math.cos(psi) * v
    return [du, dv, dr, north, east, r, rate]


def steady_turn(rudder: float, guess: tuple[float, float, float] | None = None) -> tuple[float, float, float]:
    """The steady turn (u, v, r) with the rudder held at ``rudder`` (rad), and checked to be stable.

    Found by integrating from the approach to a near-steady state and then solving the equilibrium.
    """
    if guess is None:
        sol = scipy.integrate.solve_ivp(lambda t, s: list(hull(*s, rudder)[:3]), (0.0, 3000.0),
                                        [0.0, 0.0, 0.0], method="LSODA", rtol=1e-9, atol=1e-12)
        guess = tuple(sol.y[:, -1])
    root = scipy.optimize.fsolve(lambda s: hull(*s, rudder)[:3], guess, xtol=1e-13, full_output=True)
    if root[2] != 1:
        raise RuntimeError(f"no steady turn found at rudder {rudder}: {root[3]}")
    return tuple(float(v) for v in root[0])


def straight_running_rudder() -> float:
    """The rudder angle (rad) of straight running (r = 0) at the approach speed: mariner.m's Y0, N0
    asymmetry (propeller) needs a little starboard rudder... in whichever sign it comes out."""
    return float(scipy.optimize.brentq(lambda d: steady_turn(d)[2], math.radians(-3.0), math.radians(3.0),
                                       xtol=1e-14))


def steady_rate(rudder_from_straight: float) -> tuple[float, float]:
    """Steady rate of turn (rad/s) and speed (m/s) with the rudder ``rudder_from_straight`` (rad) off the
    straight-running angle."""
    d0 = straight_running_rudder()
    u, v, r = steady_turn(d0 + rudder_from_straight)
    return r, math.hypot(U0 + u, v)


def turning_circle(rudder_from_straight: float, duration: float = 2000.0) -> dict[str, float]:
    """Turning circle: straight running at U0, then the rudder ordered ``rudder_from_straight`` (rad) off
    the straight-running angle, through mariner.m's gear.

    Returns advance, transfer, tactical diameter (m; at 90 and 180 deg of heading change, measured
    along and across the approach course from where the rudder was ordered) and the steady diameter
    2 U / r of the steady turn (m), its rate (rad/s) and speed (m/s).
    """
    d0 = straight_running_rudder()
    u0, v0, r0 = steady_turn(d0)
    order = d0 + rudder_from_straight
    s0 = [u0, v0, r0, 0.0, 0.0, 0.0, d0]

    def heading(target: float):
        def event(t, s):
            return abs(s[5]) - target
        event.terminal = False
        return event

    sol = scipy.integrate.solve_ivp(lambda t, s: derivatives(t, s, lambda _t: order), (0.0, duration), s0,
                                    method="DOP853", rtol=1e-10, atol=1e-10, max_step=2.0,
                                    events=[heading(math.pi / 2), heading(math.pi)], dense_output=True)
    if not sol.t_events[0].size or not sol.t_events[1].size:
        raise RuntimeError("the turn did not reach 180 deg")
    at90 = sol.y_events[0][0]
    at180 = sol.y_events[1][0]
    u, v, r = steady_turn(order, tuple(sol.y[:3, -1]))
    speed = math.hypot(U0 + u, v)
    return {"advance": float(at90[3]), "transfer": float(abs(at90[4])),
            "tactical_diameter": float(abs(at180[4])),
            "steady_diameter": 2.0 * speed / abs(r), "steady_rate": r, "steady_speed": speed,
            "time_90": float(sol.t_events[0][0]), "time_180": float(sol.t_events[1][0])}
