"""The seaway steering cost: the stationary mean rate of e^2 + lambda delta^2 when keeping course in waves.

In a seaway the mission's J of a course change has a companion: the cost per second of keeping
the course, ``E[e^2] + lambda E[delta^2]`` (rad^2; J accrues at this rate), e the TRUE course error
(the wave-frequency yaw included) and delta the rudder angle. Minimising it is Koyama's and
Norrbin's steering criterion (T. Koyama, "On the optimum automatic steering systems of ships at
sea", J. Soc. Naval Architects of Japan 122 (1967); N. H. Norrbin, "On the added resistance due to
steering on a straight course", 13th ITTC (1972), both as cited in T. I. Fossen, Handbook of
Marine Craft Hydrodynamics and Motion Control, Wiley (2011), ch. 12, and not checked against the
papers here; Norrbin's zig-zag report of plant.nomoto is his 1963 SSPA one): the added resistance of steering
is about proportional to it, and lambda weighs the rudder's drag against the course error's
lengthening of the track.

It is computed exactly for the linear loop the environments run, sampled at the control period
dt, by a discrete Lyapunov equation:

- the ship: the linear Nomoto model (the Norrbin term linearised away), the wave yaw moment
  entering as equivalent rudder (plant.waves), the rudder moving as plant.step moves it within
  its limits: a ramp from delta_k to delta_{k+1} = a delta_k + (1 - a) u_k over each step
  (a = exp(-dt / T_gear), 0 without a lag), or the command held (ideal gear);
- the sea: the wave yaw moment is the output of the rational shaping filter fitted to its
  spectrum at the encounter frequency (autopilot/seaway/forcing.py), driven by white noise; a weather
  helm adds its constant moment;
- the sensors: the compass course error and the gyro's rate with white noise of the given
  standard deviations per sample (or the rate differenced from the compass heading);
- the autopilot: the wave filter's (A, B, C, D) (autopilot/seaway/wave_filter.py) and the PD's discrete
  law exactly as :meth:`autopilot.PDAutopilot.step` computes it (its derivative filter
  v_k = v_{k-1} + (1 - exp(-dt/Tf)) (r_k - v_{k-1}), its integral z_{k+1} = z_k + e_k dt, without the
  clip and the anti-windup: the cost is the linear loop's, valid while the rudder stays inside its
  limits).

With X_k the closed loop's state at sample k (ship, shaping filter, rudder, wave filter, PD) and
the step's noises (measurement noise nu_k, the process noise w_k accumulated over the step),
X_{k+1} = A_cl X_k + B_nu nu_k + w'_k, and the stationary covariance S solves
``S = A_cl S A_cl^T + B_nu R B_nu^T + Q_w`` (scipy.linalg.solve_discrete_lyapunov). The cost of a
step is the integral of the quadratic form over the continuous path between the samples: with
z = [ship and shaping states, rudder, rudder slope] at the start of the step, its expectation is
``E[z^T W z] + N`` with ``W = int_0^dt exp(M^T t) Q exp(M t) dt`` (Van Loan's block exponential,
C. F. Van Loan, IEEE Trans. Automatic Control 23 (1978) 395) and N the share of the noise that
enters within the step, ``int_0^dt (dt - t) tr(G^T exp(M^T t) Q exp(M t) G) dt`` (Gauss-Legendre
quadrature, 24 nodes: exact to rounding for these smooth integrands). A weather helm's constant
moment adds its steady state's e^2 + lambda delta^2.

The equations, their sources and the tests that check them: the theory page 'The heading observer and
the seaway cost' (docs/theory/observer.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

import plant

from .._checks import real_scalar
from ..control.controller import FilterRatio, PDAutopilot
from ..control.cost import DEFAULT_WEIGHT
from .filtered import FilteredPD
from .forcing import DEFAULT_RESONANCES, ShapingFilter, fit_shaping_filter, yaw_forcing_spectrum
from .noise import SensorNoise
from .observer import DEFAULT_HEADING_NOISE, DEFAULT_RATE_NOISE, HeadingObserver, discretise, rudder_held
from .wave_filter import FilterMatrices

FloatArray = NDArray[np.float64]

_GAUSS_NODES = 24


@lru_cache(maxsize=64)
def shaping_filter(
    ship: plant.Ship, sea_state: plant.SeaState, course: float, resonances: int = DEFAULT_RESONANCES
) -> ShapingFilter:
    """The shaping filter of the wave yaw moment for ``ship`` on ``course`` (rad) in ``sea_state``; cached."""
    return fit_shaping_filter(yaw_forcing_spectrum(ship, sea_state, course), resonances)


@dataclass(frozen=True, eq=False)
class SeawayCost:
    """The stationary steering cost in a seaway and its parts (see the module docstring).

    Parameters
    ----------
    total : float
        E[e^2] + lambda E[delta^2], rad^2 (J per second of course keeping); inf if the loop is unstable.
    error : float
        E[e^2], rad^2 (the mean square true course error, a weather helm's steady error included).
    rudder : float
        lambda E[delta^2], rad^2.
    error_rms, rudder_rms : float
        sqrt(E[e^2]) and sqrt(E[delta^2]), rad.
    rudder_rate_rms : float
        RMS of (delta_{k+1} - delta_k) / dt, rad/s.
    weight : float
        lambda.
    dt : float
        Control period, s.
    stable : bool
        Whether the sampled closed loop is stable (all poles inside the unit circle).
    poles : ndarray
        Eigenvalues of A_cl.
    shaping : ShapingFilter
        The fitted wave yaw-moment filter (its fit errors say how well it represents the sea).
    """

    total: float
    error: float
    rudder: float
    error_rms: float
    rudder_rms: float
    rudder_rate_rms: float
    weight: float
    dt: float
    stable: bool
    poles: NDArray[np.complex128]
    shaping: ShapingFilter


@dataclass(frozen=True, eq=False)
class SeawayLoop:
    """The sampled closed loop of :func:`seaway_cost` (for analysis and for simulating it).

    ``X_{k+1} = a X_k + b_noise nu_k + w_k`` with nu_k ~ N(0, noise_covariance) the measurement
    noise of sample k and w_k ~ N(0, process_covariance) the process noise of the step; the
    step's cost is ``z^T W z + N`` in expectation over the step's own noise, with
    ``z = z_state X_k + z_noise nu_k``.

    Parameters
    ----------
    a, b_noise, noise_covariance, process_covariance : ndarray
    z_state, z_noise : ndarray
        z = [ship and shaping states, rudder, rudder slope] at the start of the step.
    w : ndarray
        The step's deterministic cost matrix.
    noise_cost : float
        N, the expected cost of the noise entering within the step, rad^2 s.
    rudder_next_state, rudder_next_noise : ndarray
        Rows giving delta_{k+1} from X_k and nu_k.
    rudder_index, error_index : int
        Where delta_k and e_k are in X.
    helm_input : ndarray
        Column of X_{k+1} per rad of constant weather helm.
    rudder_held : bool
        True for an ideal gear (the command held over the step), False for the ramp.
    labels : tuple of str
    dt, weight : float
    shaping : ShapingFilter
    """

    a: FloatArray
    b_noise: FloatArray
    noise_covariance: FloatArray
    process_covariance: FloatArray
    z_state: FloatArray
    z_noise: FloatArray
    w: FloatArray
    noise_cost: float
    rudder_next_state: FloatArray
    rudder_next_noise: FloatArray
    rudder_index: int
    error_index: int
    helm_input: FloatArray
    rudder_held: bool
    labels: tuple[str, ...]
    dt: float
    weight: float
    shaping: ShapingFilter

    @property
    def n_states(self) -> int:
        """Number of closed-loop states."""
        return int(self.a.shape[0])


def _pd_coefficients(ctrl: PDAutopilot, dt: float) -> tuple[float, float, float | None, float | None]:
    """(Kp, Td, alpha of the derivative filter or None, 1/Ti or None) of PDAutopilot.step's linear law."""
    kp, td = float(ctrl.gain), float(ctrl.derivative_time)
    tf = ctrl.filter_time_constant
    alpha = None if tf is None else float(-math.expm1(-dt / float(tf)))
    inv_ti = None if ctrl.integral_time is None else 1.0 / float(ctrl.integral_time)
    return kp, td, alpha, inv_ti


def _identity_filter() -> FilterMatrices:
    """The plain PD's "filter": u = [e, r] of the measurements, no states."""
    return FilterMatrices(
        np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((2, 0)), np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    )


class SeawayProblem:
    """Everything of the seaway loop that does not depend on the PD's gains, for many evaluations.

    The tuning evaluates the cost at many (Kp, Td) with the ship, sea, sensors, wave filter and the
    PD's derivative filter and integral time fixed: the discretisation, the shaping filter, the
    wave filter's matrices and the step's cost integrals are computed here once;
    :meth:`loop` then assembles the closed loop of one PD in a few array operations.

    Parameters
    ----------
    ship, sea_state, weight, course, dt, noise, resonances
        As for :func:`seaway_cost` (validated here).
    wave_filter : HeadingObserver, NotchFilter or None
        The filter (designed for this ship and dt; redesigned for ``course`` if needed), or None for
        the plain PD.
    """

    def __init__(
        self,
        ship: plant.Ship,
        sea_state: plant.SeaState,
        weight: float = DEFAULT_WEIGHT,
        *,
        course: float = 0.0,
        dt: float = 1.0,
        noise: SensorNoise | None = None,
        resonances: int = DEFAULT_RESONANCES,
        wave_filter: object = None,
    ) -> None:
        if not isinstance(ship, plant.Ship):
            raise TypeError(f"ship must be a plant.Ship, got {type(ship).__name__}")
        if not isinstance(sea_state, plant.SeaState):
            raise TypeError(f"sea_state must be a plant.SeaState, got {type(sea_state).__name__}")
        self.ship, self.sea_state = ship, sea_state
        self.weight = real_scalar("weight", weight, nonnegative=True)
        self.course = real_scalar("course", course)
        self.dt = dt = real_scalar("dt", dt, positive=True)
        if noise is None:
            noise = SensorNoise(DEFAULT_HEADING_NOISE, DEFAULT_RATE_NOISE, True)
        if not isinstance(noise, SensorNoise):
            raise TypeError(f"noise must be an autopilot.SensorNoise or None, got {type(noise).__name__}")
        self.noise = noise
        if wave_filter is None:
            mats = _identity_filter()
        else:
            FilteredPD(PDAutopilot(1.0, 1.0), wave_filter).check_ship(ship, dt)  # type and design checks
            if wave_filter.course != self.course:
                wave_filter = wave_filter.for_course(self.course)
            if isinstance(wave_filter, HeadingObserver) and wave_filter.rate_gyro != noise.rate_gyro:
                raise ValueError(
                    f"wave_filter.rate_gyro={wave_filter.rate_gyro!r} disagrees with noise.rate_gyro="
                    f"{noise.rate_gyro!r}: design the observer for the sensors the ship has"
                )
            mats = wave_filter.matrices
        self.wave_filter, self.filter_matrices = wave_filter, mats
        self.shaping = shaping_filter(ship, sea_state, self.course, resonances)

        a_c, b_c, g_c = self.continuous_model()
        nc = self.nc = a_c.shape[0]
        gear = ship.gear
        self.jumps = jumps = rudder_held(ship)
        self.lag = math.exp(-dt / gear.time_constant) if gear.time_constant > 0.0 else 0.0
        eye = np.eye(g_c.shape[1])
        self.phi, self.gamma0, self.gamma1, self.q_c = discretise(a_c, b_c, g_c, eye, dt, jumps)
        self.helm = discretise(a_c, b_c, g_c, eye, dt, True)[2]  # ZOH of a constant moment

        # within-step cost: z = [x_c, delta, slope], z' = M z + G w over the step
        nz = nc + 2
        m = np.zeros((nz, nz))
        m[:nc, :nc] = a_c
        m[:nc, nc] = b_c
        m[nc, nc + 1] = 1.0
        qz = np.zeros((nz, nz))
        qz[0, 0] = 1.0
        qz[nc, nc] = self.weight
        g = np.zeros((nz, g_c.shape[1]))
        g[:nc] = g_c
        big = np.zeros((2 * nz, 2 * nz))
        big[:nz, :nz] = -m.T
        big[:nz, nz:] = qz
        big[nz:, nz:] = m
        f = scipy.linalg.expm(big * dt)
        w = f[nz:, nz:].T @ f[:nz, nz:]
        self.w = 0.5 * (w + w.T)
        nodes, weights = np.polynomial.legendre.leggauss(_GAUSS_NODES)
        noise_cost = 0.0
        for ti, wi in zip(0.5 * dt * (nodes + 1.0), weights, strict=True):
            e = scipy.linalg.expm(m * ti) @ g
            noise_cost += 0.5 * dt * wi * (dt - ti) * float(np.trace(e.T @ qz @ e))
        self.noise_cost = noise_cost

    def continuous_model(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(A, b, G) of the ship and the shaping filter: x' = A x + b delta + G w, x = [e, r, (x3), x_s].

        The ship's linear Nomoto model, driven by the rudder and by the shaping filter's output (the
        wave yaw moment as equivalent rudder), the shaping filter driven by the white noises w.
        """
        shaping = self.shaping
        a_p, b_p = self.ship.steering.linear_coefficients
        b_p = b_p[:, 0]
        npl = a_p.shape[0]
        ns = shaping.order
        nc = npl + ns
        a_c = np.zeros((nc, nc))
        a_c[:npl, :npl] = a_p
        b_c = np.zeros(nc)
        b_c[:npl] = b_p
        g_c = np.zeros((nc, max(shaping.b.shape[1], 1)))
        if ns:
            a_c[:npl, npl:] = np.outer(b_p, shaping.c[0])
            a_c[npl:, npl:] = shaping.a
            g_c[npl:, : shaping.b.shape[1]] = shaping.b
        return a_c, b_c, g_c

    def loop(self, controller: PDAutopilot) -> SeawayLoop:
        """The closed loop with the PD ``controller`` (scalar gains) behind this problem's wave filter."""
        if not isinstance(controller, PDAutopilot):
            raise TypeError(f"controller must be a PDAutopilot, got {type(controller).__name__}")
        if controller.shape != ():
            raise ValueError(f"controller must have scalar gains, got shape {controller.shape}")
        if isinstance(controller.derivative_filter, FilterRatio) and float(controller.derivative_time) <= 0:
            raise ValueError("derivative_time must be > 0 with a FilterRatio derivative filter")
        dt, nc, mats, noise = self.dt, self.nc, self.filter_matrices, self.noise
        kp, td, alpha, inv_ti = _pd_coefficients(controller, dt)
        nf = mats.n_states
        gyro = noise.rate_gyro
        # closed-loop state X = [x_c, delta_k, s_{k-1}, v_{k-1}, z_k, e_m,k-1]
        labels = (
            [f"x{i}" for i in range(nc)]
            + ["rudder"]
            + [f"filter{i}" for i in range(nf)]
            + (["pd_rate"] if alpha is not None else [])
            + (["pd_integral"] if inv_ti is not None else [])
            + ([] if gyro else ["last_compass_error"])
        )
        n = len(labels)
        i_d = nc
        i_f = slice(nc + 1, nc + 1 + nf)
        i_v = labels.index("pd_rate") if alpha is not None else None
        i_z = labels.index("pd_integral") if inv_ti is not None else None
        i_last = n - 1 if not gyro else None
        # measurements m_k = [e_m, r_m, delta_k] = mx X + mn nu, nu = [v_e, v_r]
        mx = np.zeros((3, n))
        mn = np.zeros((3, 2))
        mx[0, 0] = 1.0
        mn[0, 0] = 1.0
        if gyro:
            mx[1, 1] = 1.0
            mn[1, 1] = 1.0
        else:  # the differenced compass course error
            mx[1, 0] = 1.0 / dt
            mx[1, i_last] = -1.0 / dt
            mn[1, 0] = 1.0 / dt
        mx[2, i_d] = 1.0
        # filter output u_hat = C s + D m
        sel_f = np.zeros((nf, n))
        sel_f[:, i_f] = np.eye(nf)
        ux = mats.c @ sel_f + mats.d @ mx
        un = mats.d @ mn
        # PD: v_k = (1 - alpha) v_{k-1} + alpha r_hat (or r_hat); u = -Kp (e_hat + Td v_k + z_k / Ti)
        if alpha is not None:
            vx = alpha * ux[1]
            vx[i_v] += 1.0 - alpha
            vn = alpha * un[1]
        else:
            vx, vn = ux[1].copy(), un[1].copy()
        fx = -kp * (ux[0] + td * vx)
        fn = -kp * (un[0] + td * vn)
        if inv_ti is not None:
            fx[i_z] += -kp * inv_ti
        # delta_{k+1} = lag delta_k + (1 - lag) u_k
        dx = (1.0 - self.lag) * fx
        dx[i_d] += self.lag
        dn = (1.0 - self.lag) * fn
        a = np.zeros((n, n))
        bn = np.zeros((n, 2))
        a[:nc, :nc] = self.phi
        a[:nc, i_d] += self.gamma0
        a[:nc] += np.outer(self.gamma1, dx)
        bn[:nc] = np.outer(self.gamma1, dn)
        a[i_d] = dx
        bn[i_d] = dn
        if nf:
            a[i_f] = mats.a @ sel_f + mats.b @ mx
            bn[i_f] = mats.b @ mn
        if alpha is not None:
            a[i_v] = vx
            bn[i_v] = vn
        if inv_ti is not None:
            a[i_z] = ux[0] * dt
            a[i_z, i_z] += 1.0
            bn[i_z] = un[0] * dt
        if not gyro:
            a[i_last] = mx[0]
            bn[i_last] = mn[0]
        q_w = np.zeros((n, n))
        q_w[:nc, :nc] = self.q_c
        r_nu = np.diag([noise.heading**2, noise.rate**2 if gyro else 0.0])
        helm_col = np.zeros(n)
        helm_col[:nc] = self.helm
        # z at the start of step k from X_k and nu_k
        nz = nc + 2
        zx = np.zeros((nz, n))
        zn = np.zeros((nz, 2))
        zx[:nc, :nc] = np.eye(nc)
        if self.jumps:  # the command held: delta(t) = delta_{k+1}, no slope
            zx[nc] = dx
            zn[nc] = dn
        else:  # a ramp from delta_k with slope (delta_{k+1} - delta_k) / dt
            zx[nc, i_d] = 1.0
            zx[nc + 1] = dx / dt
            zx[nc + 1, i_d] -= 1.0 / dt
            zn[nc + 1] = dn / dt
        return SeawayLoop(
            a,
            bn,
            r_nu,
            q_w,
            zx,
            zn,
            self.w,
            self.noise_cost,
            dx,
            dn,
            i_d,
            0,
            helm_col,
            self.jumps,
            tuple(labels),
            dt,
            self.weight,
            self.shaping,
        )

    def cost(self, controller: PDAutopilot) -> SeawayCost:
        """The :class:`SeawayCost` of the PD ``controller`` in this problem."""
        return cost_of_loop(self.loop(controller), self.sea_state.weather_helm)

    def course_change(
        self, controller: PDAutopilot, step: float, loop: SeawayLoop | None = None
    ) -> tuple[float, float, float]:
        """J = int (e^2 + lambda delta^2) dt of a course change of ``step`` rad on the sampled, calm loop.

        The ship starts at rest on the old course (e = -step, r = 0, rudder amidships), the wave filter
        at rest on that first measurement (its ``initial_state``), the PD's derivative filter on the
        filtered rate, its integral zero: the start of an environment's episode. With X_{k+1} = A X_k
        and the step's cost ``X_k^T Z^T W Z X_k``, J = X_0^T P X_0 with P = A^T P A + Z^T W Z
        (scipy.linalg.solve_discrete_lyapunov). Unlike autopilot.cost (the continuous loop), this J
        includes the sampling and the wave filter.

        Parameters
        ----------
        controller : PDAutopilot
        step : float
            Course change, rad.
        loop : SeawayLoop, optional
            The loop of ``controller`` if already built.

        Returns
        -------
        (float, float, float)
            J, int e^2 dt, lambda int delta^2 dt (rad^2 s); inf if the loop is unstable.
        """
        loop = self.loop(controller) if loop is None else loop
        if not np.all(np.abs(np.linalg.eigvals(loop.a)) < 1.0):
            return math.inf, math.inf, math.inf
        x0 = self._start_state(controller, loop, real_scalar("step", step))
        zw = loop.z_state.T @ loop.w @ loop.z_state
        p = scipy.linalg.solve_discrete_lyapunov(loop.a.T, 0.5 * (zw + zw.T))
        total = float(x0 @ p @ x0)
        nc = self.nc
        # the rudder's share: the same sum with the rudder term's matrix alone (the ramp's or the hold's)
        rudder_w = _rudder_step_matrix(self.dt, self.jumps, nc)
        zr = loop.z_state.T @ rudder_w @ loop.z_state
        pr = scipy.linalg.solve_discrete_lyapunov(loop.a.T, 0.5 * (zr + zr.T))
        rudder = self.weight * float(x0 @ pr @ x0)
        return total, total - rudder, rudder

    def _start_state(self, controller: PDAutopilot, loop: SeawayLoop, step: float) -> FloatArray:
        """X_0 of a course change (see :meth:`course_change`)."""
        n = loop.n_states
        x0 = np.zeros(n)
        x0[0] = -step
        m0 = np.array([-step, 0.0, 0.0])
        labels = loop.labels
        if self.filter_matrices.n_states:
            first = labels.index("filter0")
            s0 = self.wave_filter.initial_state(m0)[0]
            x0[first : first + s0.size] = s0
        if "pd_rate" in labels:  # PDPolicy starts its filter on the first filtered rate
            mats = self.filter_matrices
            s = (
                x0[labels.index("filter0") : labels.index("filter0") + mats.n_states]
                if mats.n_states
                else np.zeros(0)
            )
            x0[labels.index("pd_rate")] = float(mats.c[1] @ s + mats.d[1] @ m0)
        if "last_compass_error" in labels:  # the first compass rate is 0 (nothing to difference)
            x0[labels.index("last_compass_error")] = -step
        return x0


def _rudder_step_matrix(dt: float, held: bool, nc: int) -> FloatArray:
    """The matrix of int delta^2 dt over a step in z = [x_c, delta, slope] (the ramp, or the held command)."""
    w = np.zeros((nc + 2, nc + 2))
    if held:
        w[nc, nc] = dt
    else:  # int_0^dt (d + s t)^2 dt = d^2 dt + d s dt^2 + s^2 dt^3 / 3
        w[nc, nc] = dt
        w[nc, nc + 1] = w[nc + 1, nc] = 0.5 * dt * dt
        w[nc + 1, nc + 1] = dt**3 / 3.0
    return w


def _split(controller: object) -> tuple[PDAutopilot, object]:
    """(the PD, its wave filter or None) of a PDAutopilot or a FilteredPD."""
    if isinstance(controller, FilteredPD):
        return controller.controller, controller.wave_filter
    if isinstance(controller, PDAutopilot):
        return controller, None
    raise TypeError(f"controller must be a PDAutopilot or a FilteredPD, got {type(controller).__name__}")


def seaway_cost(
    ship: plant.Ship,
    controller: PDAutopilot | FilteredPD,
    sea_state: plant.SeaState,
    weight: float = DEFAULT_WEIGHT,
    *,
    course: float = 0.0,
    dt: float = 1.0,
    noise: SensorNoise | None = None,
    resonances: int = DEFAULT_RESONANCES,
) -> SeawayCost:
    """The stationary cost rate E[e^2] + lambda E[delta^2] of keeping ``course`` in ``sea_state``.

    Parameters
    ----------
    ship : plant.Ship
        The ship (its linear Nomoto model, gear and hull; a Norrbin term is linearised away).
    controller : PDAutopilot or FilteredPD
        The plain PD (acting on the measurements) or the PD behind a wave filter (designed for this
        ship and dt; redesigned for ``course`` when it was designed for another).
    sea_state : plant.SeaState
        The sea (a calm sea leaves the sensor noise and the weather helm).
    weight : float, optional
        lambda (>= 0). Default 0.1.
    course : float, optional
        The course kept, rad (true). Default 0.
    dt : float, optional
        Control period, s (> 0). Default 1 (the environments').
    noise : SensorNoise, optional
        The sensors' white noise (autopilot.simulation.sensing.sensor_noise gives an environment's). Default:
        compass 0.3 deg, rate gyro 0.02 deg/s.
    resonances : int, optional
        Band-pass resonances of the shaping filter (autopilot.seaway.fit_shaping_filter). Default 4.

    Returns
    -------
    SeawayCost
        ``total`` in rad^2 (J per second), its parts, RMS error, rudder and rudder rate, the
        shaping filter with its fit errors. An unstable sampled loop has infinite cost.

    Raises
    ------
    TypeError, ValueError
        Wrong types, a negative weight, a filter designed for another ship or dt, a filter's gyro
        disagreeing with ``noise``.
    """
    pd, wf = _split(controller)
    problem = SeawayProblem(
        ship, sea_state, weight, course=course, dt=dt, noise=noise, resonances=resonances, wave_filter=wf
    )
    return problem.cost(pd)


def cost_of_loop(loop: SeawayLoop, weather_helm: float = 0.0) -> SeawayCost:
    """The :class:`SeawayCost` of a built :class:`SeawayLoop` (a constant ``weather_helm``, rad, added)."""
    poles = np.linalg.eigvals(loop.a)
    inf = math.inf
    if not np.all(np.abs(poles) < 1.0):
        return SeawayCost(inf, inf, inf, inf, inf, inf, loop.weight, loop.dt, False, poles, loop.shaping)
    drive = loop.b_noise @ loop.noise_covariance @ loop.b_noise.T + loop.process_covariance
    cov = scipy.linalg.solve_discrete_lyapunov(loop.a, 0.5 * (drive + drive.T))
    cov = 0.5 * (cov + cov.T)
    zcov = loop.z_state @ cov @ loop.z_state.T + loop.z_noise @ loop.noise_covariance @ loop.z_noise.T
    step_cost = float(np.sum(loop.w * zcov)) + loop.noise_cost
    i_d = loop.rudder_index
    # E[delta^2] over the step (the ramp's mean square) from the samples' covariance
    d0 = np.zeros(loop.n_states)
    d0[i_d] = 1.0
    d1 = loop.rudder_next_state
    var0 = float(d0 @ cov @ d0)
    var1 = float(d1 @ cov @ d1 + loop.rudder_next_noise @ loop.noise_covariance @ loop.rudder_next_noise)
    cross = float(d0 @ cov @ d1)
    # the rudder's mean square over the step: the ramp's (d0^2 + d0 d1 + d1^2) / 3, or the held command's
    rudder_ms = var1 if loop.rudder_held else (var0 + cross + var1) / 3.0
    diff = d1 - d0
    rate_ms = float(
        diff @ cov @ diff + loop.rudder_next_noise @ loop.noise_covariance @ loop.rudder_next_noise
    )
    rate_ms /= loop.dt**2
    total = step_cost / loop.dt
    rudder_part = loop.weight * rudder_ms
    error_ms = total - rudder_part
    if weather_helm != 0.0:
        steady = np.linalg.solve(np.eye(loop.n_states) - loop.a, loop.helm_input * weather_helm)
        e_ss, d_ss = float(steady[loop.error_index]), float(steady[i_d])
        error_ms += e_ss**2
        rudder_ms += d_ss**2
        rudder_part = loop.weight * rudder_ms
        total = error_ms + rudder_part
    return SeawayCost(
        total,
        error_ms,
        rudder_part,
        math.sqrt(max(error_ms, 0.0)),
        math.sqrt(max(rudder_ms, 0.0)),
        math.sqrt(max(rate_ms, 0.0)),
        loop.weight,
        loop.dt,
        True,
        poles,
        loop.shaping,
    )
