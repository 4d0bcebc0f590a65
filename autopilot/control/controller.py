"""The PD autopilot: the control law, its state, its transfer function and its policy.

The autopilot turns the course error e = psi - psi_ref (wrapped, rad) and the
measured rate of turn r (rad/s) into a rudder command (the theory page 'The PD autopilot and its
optimal tuning', docs/theory/autopilot.md)::

    delta_c = -Kp (e + Td v + z / Ti),      clipped to +-rudder_limit

where v is the derivative signal: the measured rate of turn itself (for a
constant ordered course e' = r), or, with a derivative filter, r passed
through a first-order lag ``Tf v' + v = r`` (Tf a time constant, or Td / N for
the usual "N" parametrisation); and z = integral of e dt is the optional
integral action (Ti the integral time), with anti-windup by conditional
integration (the integrator stops while the command is saturated and the error
would drive it further into saturation; Astrom and Hagglund 2006, 3.5).

The derivative acts on the measured rate, not on the error, so a step in the
ordered course gives no derivative kick; for the loop analysis this is the
same controller as ``C(s) = Kp (1 + Td s / (Tf s + 1) + 1 / (Ti s))`` acting on
e (the loop gain seen from the rudder is identical).

Controller state. Without filter and integral the law is memoryless:
:meth:`autopilot.PDAutopilot.command` is the whole controller. With either, the state is
explicit, a :class:`PDState` of arrays (one entry per ship of a batch),
created by :meth:`autopilot.PDAutopilot.initial_state` and advanced by the pure function
:meth:`autopilot.PDAutopilot.step`; nothing is hidden in the controller object, which is
a frozen set of parameters. :class:`PDPolicy` wraps a controller as a callable
from an environment observation to an action, and is the one place that keeps
state between calls (documented there, with ``reset``).

Gains may be arrays: every parameter broadcasts against the errors and rates,
so one controller object can steer a batch of ships with a batch of candidate
gains.

Sources: T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion
Control (2011), 12.2 (PID heading autopilots); K. J. Astrom and T. Hagglund,
Advanced PID Control, ISA (2006), chapter 3 (derivative filter, anti-windup).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from compass.frames import wrap_angle
from plant.gear import DEFAULT_RUDDER_LIMIT

from .._checks import real_array, real_scalar

if TYPE_CHECKING:  # python-control is imported where a transfer function is built
    import control

Param = float | NDArray[np.float64]

# Observation layout of envs/ (the page 'Environments', docs/environments.md): [0] compass course error (rad),
# [1] measured rate of turn (rad/s), [2] rudder angle, [3] sin, [4] cos of compass heading, [5] roll.
OBS_COURSE_ERROR = 0
OBS_RATE_OF_TURN = 1
OBS_SIZE = 6

DEFAULT_FILTER_RATIO = 10.0
"""N of the derivative filter Tf = Td / N that :meth:`autopilot.PDAutopilot.to_control` gives a PD without one
when its derivative must act on the course error (``derivative_on="error"``): a proper C(s)
whose derivative acts up to about 10 / Td rad/s, a decade above the loop's bandwidth."""

DERIVATIVE_INPUTS = ("rate", "error")
"""What the derivative of :meth:`autopilot.PDAutopilot.to_control` acts on: the measured rate (as
the autopilot) or the course error (the textbook C(s))."""


@dataclass(frozen=True)
class FilterRatio:
    """Derivative filter given by the ratio N: filter time constant Tf = Td / N.

    Parameters
    ----------
    n : float
        The ratio N (> 0, dimensionless); 5 to 20 is usual: the derivative acts
        up to about N / Td rad/s.
    """

    n: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "n", real_scalar("FilterRatio.n", self.n, positive=True))


class PDState(NamedTuple):
    """State of a PD autopilot with a derivative filter and/or integral action.

    Parameters
    ----------
    rate_filtered : ndarray
        Output v of the derivative filter, rad/s (equals the measured rate when
        the controller has no filter).
    integral : ndarray
        Integral of the course error, z = int e dt, rad s (0 without integral action).
    """

    rate_filtered: NDArray[np.float64]
    integral: NDArray[np.float64]


def _param(name: str, value: ArrayLike, **conditions: bool) -> Param:
    """A controller parameter: a float for a scalar, a read-only float64 array otherwise."""
    if np.ndim(value) == 0:
        return real_scalar(name, value.item() if isinstance(value, np.ndarray) else value, **conditions)
    arr = real_array(name, value, **conditions).copy()
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class PDAutopilot:
    """PD heading autopilot, optionally with a derivative filter and integral action.

    ``delta_c = -Kp (e + Td v + z / Ti)`` clipped to ``+-rudder_limit`` (see the
    module docstring).

    Parameters
    ----------
    gain : float or array_like
        Kp, rad of rudder per rad of course error (> 0, finite). An array
        steers a batch of ships (broadcast against the errors).
    derivative_time : float or array_like
        Td, s (>= 0, finite).
    derivative_filter : None, float or FilterRatio, optional
        None (default): no filter, the measured rate is used as it is. A float:
        the filter time constant Tf, s (> 0). A :class:`FilterRatio`: Tf = Td / N.
    integral_time : None or float or array_like, optional
        Ti, s (> 0). None (default): no integral action.
    rudder_limit : float, optional
        Largest command either side, rad (> 0, +inf for none). Default 35 deg.
        Used to clip the command and for anti-windup; the loop analysis
        (cost, tune) is linear and ignores it.
    """

    gain: Param
    derivative_time: Param
    derivative_filter: Param | FilterRatio | None = None
    integral_time: Param | None = None
    rudder_limit: float = DEFAULT_RUDDER_LIMIT

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", _param("gain", self.gain, positive=True))
        object.__setattr__(
            self, "derivative_time", _param("derivative_time", self.derivative_time, nonnegative=True)
        )
        f = self.derivative_filter
        if f is not None and not isinstance(f, FilterRatio):
            try:
                f = _param("derivative_filter", f, positive=True)
            except TypeError as exc:
                raise TypeError(
                    f"derivative_filter must be None, a time constant in s (> 0) or a FilterRatio, "
                    f"got {self.derivative_filter!r}"
                ) from exc
        object.__setattr__(self, "derivative_filter", f)
        if self.integral_time is not None:
            object.__setattr__(
                self, "integral_time", _param("integral_time", self.integral_time, positive=True)
            )
        object.__setattr__(
            self, "rudder_limit", real_scalar("rudder_limit", self.rudder_limit, positive=True,
                                              allow_inf=True)
        )
        try:
            np.broadcast_shapes(*(np.shape(p) for p in self._array_params()))
        except ValueError as exc:
            shapes = {f.name: np.shape(getattr(self, f.name)) for f in fields(self)}
            raise ValueError(f"controller parameters must broadcast together, got shapes {shapes}") from exc

    def _array_params(self) -> list[Param]:
        out = [self.gain, self.derivative_time]
        if self.derivative_filter is not None and not isinstance(self.derivative_filter, FilterRatio):
            out.append(self.derivative_filter)
        if self.integral_time is not None:
            out.append(self.integral_time)
        return out

    # Parameters may be arrays, so equality and hashing compare values, not array identity.
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PDAutopilot):
            return NotImplemented
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, FilterRatio) or isinstance(b, FilterRatio) or a is None or b is None:
                if a != b:
                    return False
            elif not np.array_equal(a, b):
                return False
        return True

    def __hash__(self) -> int:
        def key(v: object) -> object:
            return (np.shape(v), np.asarray(v).tobytes()) if isinstance(v, np.ndarray) else v

        return hash(tuple(key(getattr(self, f.name)) for f in fields(self)))

    # ------------------------------------------------------------------ derived
    @property
    def shape(self) -> tuple[int, ...]:
        """Broadcast shape of the parameters (() for a single controller)."""
        return np.broadcast_shapes(*(np.shape(p) for p in self._array_params()))

    @property
    def filter_time_constant(self) -> Param | None:
        """Tf, s, of the derivative filter (None without a filter)."""
        f = self.derivative_filter
        if isinstance(f, FilterRatio):
            return self.derivative_time / f.n
        return f

    @property
    def has_state(self) -> bool:
        """True when the controller has a derivative filter or integral action (see PDState)."""
        return self.derivative_filter is not None or self.integral_time is not None

    # ------------------------------------------------------------ control law
    def _law(self, error: NDArray, rate: NDArray, integral: NDArray | float, feed_forward: ArrayLike = 0.0
             ) -> tuple[NDArray, NDArray]:
        """Unclipped and clipped command, rad (the feed-forward rudder added before the clip)."""
        total = error + self.derivative_time * rate
        if self.integral_time is not None:
            total = total + integral / self.integral_time
        raw = -self.gain * total
        if np.any(feed_forward):
            raw = raw + np.asarray(real_array("feed_forward", feed_forward))
        return raw, np.clip(raw, -self.rudder_limit, self.rudder_limit)

    def command(self, error: ArrayLike, rate: ArrayLike, feed_forward: ArrayLike = 0.0
                ) -> NDArray[np.float64] | float:
        """Rudder command of the memoryless PD law, rad.

        ``delta_c = clip(-Kp (e + Td r) + delta_ff, +-rudder_limit)``, broadcast over the
        errors, rates and (array) parameters; ``feed_forward`` delta_ff (rad, default 0) is the
        rudder of a turn's reference (autopilot.TurningPD).

        Parameters
        ----------
        error : float or array_like
            Course error e = psi - psi_ref, rad (wrapped to [-pi, pi) here).
        rate : float or array_like
            Measured rate of turn, rad/s.

        Returns
        -------
        float or ndarray
            The command, rad; a float when everything is scalar.

        Raises
        ------
        ValueError
            If the controller has a filter or integral action (it then has a
            state: use :meth:`step`), or the inputs are not finite or do not broadcast.
        """
        if self.has_state:
            raise ValueError(
                "command() is the memoryless PD law; this controller has state "
                f"(derivative_filter={self.derivative_filter!r}, integral_time={self.integral_time!r}): "
                "use initial_state() and step(state, error, rate, dt)"
            )
        e, r = self._inputs(error, rate)
        _, out = self._law(e, r, 0.0, feed_forward)
        return float(out) if np.ndim(out) == 0 else out

    def _inputs(self, error: ArrayLike, rate: ArrayLike) -> tuple[NDArray, NDArray]:
        e = np.asarray(wrap_angle(real_array("error", error)))
        r = real_array("rate", rate)
        try:
            np.broadcast_shapes(e.shape, r.shape, self.shape)
        except ValueError as exc:
            raise ValueError(
                f"error {e.shape}, rate {r.shape} and controller parameters {self.shape} must broadcast"
            ) from exc
        return e, r

    def initial_state(self, shape: int | tuple[int, ...] = (), rate: ArrayLike = 0.0) -> PDState:
        """State at the start of a run: filter at rest on ``rate``, integral zero.

        Parameters
        ----------
        shape : int or tuple of int, optional
            Batch shape (number of ships). Default (): one ship.
        rate : float or array_like, optional
            Measured rate of turn at the start, rad/s: the filter starts on it,
            so a ship already turning gives no filter transient.
        """
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        r = np.broadcast_to(real_array("rate", rate), shape).astype(np.float64)
        return PDState(rate_filtered=r.copy(), integral=np.zeros(shape))

    def step(
        self, state: PDState, error: ArrayLike, rate: ArrayLike, dt: float, feed_forward: ArrayLike = 0.0
    ) -> tuple[NDArray[np.float64], PDState]:
        """Advance the controller by one sample of length dt; return (command, new state).

        With measurements e_k, r_k the filter is updated first,
        ``v_k = v_{k-1} + (1 - exp(-dt/Tf)) (r_k - v_{k-1})`` (exact for a rate
        held over the sample), the command is
        ``u_k = clip(-Kp (e_k + Td v_k + z_k / Ti))``, then the integral advances,
        ``z_{k+1} = z_k + e_k dt``, except while the unclipped command is beyond the
        rudder limit and e_k would drive it further (anti-windup). Pure: the
        state passed in is not changed. Works for stateless controllers too
        (the state is then carried unchanged).

        Parameters
        ----------
        state : PDState
            Current state (from :meth:`initial_state` or a previous step).
        error, rate : float or array_like
            Course error, rad (wrapped here), and measured rate of turn, rad/s.
        dt : float
            Sample time, s (> 0).
        feed_forward : float or array_like, optional
            Rudder added to the PD's command before the clip, rad (default 0): a turn's
            feed-forward (autopilot.TurningPD); the anti-windup sees the total.
        """
        if not isinstance(state, PDState):
            raise TypeError(f"state must be a PDState (from initial_state()), got {type(state).__name__}")
        dt = real_scalar("dt", dt, positive=True)
        e, r = self._inputs(error, rate)
        tf = self.filter_time_constant
        v_prev, z = state
        if tf is None:
            v = np.broadcast_to(r, np.broadcast_shapes(r.shape, np.shape(v_prev))).astype(np.float64)
        else:
            v = v_prev + (-np.expm1(-dt / tf)) * (r - v_prev)
        raw, out = self._law(e, v, z, feed_forward)
        if self.integral_time is not None:
            # Conditional integration: u = -Kp z / Ti + ..., so integrating e > 0 lowers u.
            winding = ((raw > self.rudder_limit) & (e < 0)) | ((raw < -self.rudder_limit) & (e > 0))
            z_new = np.where(winding, z, z + e * dt)
        else:
            z_new = np.broadcast_to(z, np.shape(raw)).astype(np.float64)
        shape = np.shape(out)
        return np.asarray(out, dtype=np.float64), PDState(
            np.broadcast_to(v, shape).astype(np.float64), np.broadcast_to(z_new, shape).astype(np.float64)
        )

    # ----------------------------------------------------- frequency domain
    def transfer_function(self) -> control.TransferFunction:
        """C(s) from course error to minus the rudder command, rad/rad.

        ``C(s) = Kp (1 + Td s / (Tf s + 1) + 1 / (Ti s))`` (terms absent when
        the filter or integral is absent). Without a filter C(s) is improper
        (``Kp (Td s + 1)``); the loop C G with a Nomoto model is proper. The autopilot's
        derivative acts on the measured rate, not on e: for a proper system with named signals use
        :meth:`to_control` (``derivative_on="error"`` gives this C(s) with the default filter).

        Raises
        ------
        ValueError
            If the parameters are arrays (a transfer function is one controller).
        """
        import control

        if self.shape != ():
            raise ValueError(f"transfer_function() needs scalar parameters, got shape {self.shape}")
        kp, td = float(self.gain), float(self.derivative_time)
        tf = self.filter_time_constant
        # Proportional-derivative part as num/den polynomials in s.
        if tf is None or tf == 0.0:
            num, den = np.array([kp * td, kp]), np.array([1.0])
        else:
            num, den = kp * np.array([tf + td, 1.0]), np.array([float(tf), 1.0])
        if self.integral_time is not None:
            ti = float(self.integral_time)
            # Kp/(Ti s) + num/den = (Kp den + Ti s num) / (Ti s den)
            num = np.polyadd(kp * den, ti * np.polymul([1.0, 0.0], num))
            den = ti * np.polymul([1.0, 0.0], den)
        return control.tf(np.trim_zeros(num, "f") if np.any(num) else [0.0], den)

    def to_control(self, derivative_on: str = "rate", name: str = "pd") -> control.StateSpace:
        """The (linear, unclipped) PD as a python-control state space with named signals.

        ``derivative_on="rate"`` (default) is the autopilot as it steers: inputs ``course_error``
        (e, rad) and ``rate_of_turn`` (the measured r, rad/s), output ``delta_c`` (rad),
        ``delta_c = -Kp (e + Td v + z / Ti)``; state ``rate_filtered`` (v, rad/s, ``Tf v' = r - v``)
        with a derivative filter, ``integral`` (z, rad s, ``z' = e``) with integral action. Without
        either it is a static gain, exact and proper: no filter is needed, since r is measured.

        ``derivative_on="error"`` is the textbook controller on the error alone, input
        ``course_error``, ``delta_c = -C(s) e`` with C(s) of :meth:`transfer_function`. Its
        derivative needs a filter to be proper: the controller's own, else Tf = Td / N with
        N = DEFAULT_FILTER_RATIO (10); state ``error_filtered`` (w, ``Tf w' = e - w``, so that
        ``Td (e - w) / Tf`` is the filtered derivative ``Td s / (Tf s + 1) e``). Only the gains
        matter for the loop analysis; a step in the set course then kicks the rudder, which the
        autopilot's own law does not.

        Parameters
        ----------
        derivative_on : {"rate", "error"}, optional
            Where the derivative acts. Default "rate".
        name : str, optional
            The system's name (interconnect prefixes its states with it). Default "pd".

        Returns
        -------
        control.StateSpace

        Raises
        ------
        ValueError
            Array parameters (a system is one controller), or an unknown ``derivative_on``.
        """
        import control

        if self.shape != ():
            raise ValueError(f"to_control() needs scalar parameters, got shape {self.shape}")
        if derivative_on not in DERIVATIVE_INPUTS:
            raise ValueError(f"derivative_on must be one of {DERIVATIVE_INPUTS}, got {derivative_on!r}")
        kp, td = float(self.gain), float(self.derivative_time)
        on_error = derivative_on == "error"
        tf = self.filter_time_constant
        if on_error and tf is None and td > 0.0:
            tf = td / DEFAULT_FILTER_RATIO
        inputs = ["course_error"] if on_error else ["course_error", "rate_of_turn"]
        # One first-order state per row: (name, pole, B row, C entry); D the static part.
        rows: list[tuple[str, float, list[float], float]] = []
        d = [-kp] if on_error else [-kp, -kp * td]
        if tf is not None and on_error and td > 0.0:  # Td (e - w) / Tf, Tf w' = e - w
            tf = float(tf)
            rows.append(("error_filtered", -1.0 / tf, [1.0 / tf], kp * td / tf))
            d[0] -= kp * td / tf
        elif tf is not None and not on_error:  # Td v, Tf v' = r - v
            tf = float(tf)
            rows.append(("rate_filtered", -1.0 / tf, [0.0, 1.0 / tf], -kp * td))
            d[1] = 0.0
        if self.integral_time is not None:  # z' = e
            rows.append(("integral", 0.0, [1.0] + [0.0] * (len(inputs) - 1), -kp / float(self.integral_time)))
        n = len(rows)
        a = np.diag([r[1] for r in rows]).reshape(n, n)
        b = np.array([r[2] for r in rows]).reshape(n, len(inputs))
        c = np.array([r[3] for r in rows]).reshape(1, n)
        return control.ss(a, b, c, np.array([d]), inputs=inputs, outputs=["delta_c"],
                          states=[r[0] for r in rows], name=name)

    def policy(self, rudder_limit: ArrayLike | None = None, dt: float | None = None) -> PDPolicy:
        """This controller as a policy for the environments (see :class:`PDPolicy`)."""
        return PDPolicy(self, rudder_limit=rudder_limit, dt=dt)


class HoldsPD:
    """The gains of the :class:`PDAutopilot` an object holds as ``controller``, read as its own.

    Shared by the objects built round one PD (autopilot.FilteredPD, autopilot.TuningResult): their
    ``gain`` and ``derivative_time`` are the controller's, never a copy that could go stale.
    """

    controller: PDAutopilot

    @property
    def gain(self) -> float:
        """Kp of the PD, rad/rad (of a tuning result: the optimum)."""
        return float(self.controller.gain)

    @property
    def derivative_time(self) -> float:
        """Td of the PD, s (of a tuning result: the optimum)."""
        return float(self.controller.derivative_time)


class PDPolicy:
    """A PD autopilot as a callable from an environment observation to an action.

    Observation layout (docs/environments.md): ``obs[..., 0]`` the course error as the
    compass shows it (rad), ``obs[..., 1]`` the measured rate of turn (rad/s);
    the other entries are not used. The action is the command as a fraction
    of the ship's rudder limit, clipped to [-1, 1], float32, shape (1,) for one
    observation of shape (6,) and (N, 1) for a batch (N, 6).

    State. A memoryless controller (no filter, no integral) gives a pure
    policy. Otherwise the policy keeps a :class:`PDState` between calls (one
    row per ship of the batch), created at the first call after construction
    or :meth:`reset` (filter starting on the measured rate, integral zero),
    and advanced by ``dt`` each call; a change of batch shape without
    :meth:`reset` is an error. ``reset(mask)`` restarts chosen ships only (for
    a vector environment's autoreset).

    Parameters
    ----------
    controller : PDAutopilot
        The controller; its parameters broadcast against the batch.
    rudder_limit : float or array_like, optional
        The ship's rudder limit, rad (> 0, finite; per ship for a batch). Default:
        the controller's rudder_limit.
    dt : float, optional
        Time between calls, s (> 0); required when the controller has state.
    """

    def __init__(self, controller: PDAutopilot, rudder_limit: ArrayLike | None = None,
                 dt: float | None = None) -> None:
        if not isinstance(controller, PDAutopilot):
            raise TypeError(f"controller must be a PDAutopilot, got {type(controller).__name__}")
        limit = controller.rudder_limit if rudder_limit is None else rudder_limit
        limit = real_array("rudder_limit", limit, positive=True)
        if controller.has_state and dt is None:
            raise ValueError("dt must be given (s, > 0) for a controller with a filter or integral action")
        self.controller = controller
        self.rudder_limit = limit
        self.dt = None if dt is None else real_scalar("dt", dt, positive=True)
        self._state: PDState | None = None
        self._restart: NDArray[np.bool_] | None = None

    @property
    def state(self) -> PDState | None:
        """The controller state (None before the first call, or for a memoryless controller)."""
        return self._state

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Restart the controller state: all ships (mask None) or those where ``mask`` is True."""
        if mask is None or self._state is None:
            self._state, self._restart = None, None
            return
        m = np.asarray(mask, dtype=bool)
        if m.shape != self._state.integral.shape:
            raise ValueError(f"mask must have the batch shape {self._state.integral.shape}, got {m.shape}")
        self._restart = m if self._restart is None else (self._restart | m)

    def __call__(self, observation: ArrayLike, feed_forward: ArrayLike = 0.0) -> NDArray[np.float32]:
        """The action for ``observation`` ((6,) or (N, 6)); ``feed_forward`` (rad, per ship) is added to
        the PD's command (:meth:`PDAutopilot.step`)."""
        obs = real_array("observation", observation)
        if obs.ndim not in (1, 2) or obs.shape[-1] != OBS_SIZE:
            raise ValueError(f"observation must have shape ({OBS_SIZE},) or (N, {OBS_SIZE}), got {obs.shape}")
        error, rate = obs[..., OBS_COURSE_ERROR], obs[..., OBS_RATE_OF_TURN]
        c = self.controller
        if not c.has_state:
            u = np.asarray(c.command(error, rate, feed_forward))
        else:
            if self._state is None:
                self._state = c.initial_state(error.shape, rate)
            elif self._state.integral.shape != error.shape:
                raise ValueError(
                    f"observation batch shape {error.shape} differs from the policy state "
                    f"{self._state.integral.shape}: call reset() first"
                )
            if self._restart is not None:
                fresh = c.initial_state(error.shape, rate)
                self._state = PDState(*(np.where(self._restart, f, s) for f, s in
                                        zip(fresh, self._state, strict=True)))
                self._restart = None
            u, self._state = c.step(self._state, error, rate, self.dt, feed_forward)
        action = np.clip(u / self.rudder_limit, -1.0, 1.0).astype(np.float32)
        return action[..., np.newaxis]
