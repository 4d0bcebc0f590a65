"""CourseKeepingVectorEnv: N ships stepped together in numpy, on gymnasium's CartPoleVectorEnv pattern.

The same batched co-simulation as the single environment (:mod:`envs.cosim`), at N =
num_envs. Sub-environment i has its own random stream (envs.streams: counter-based, keyed by its
seed): ``reset(seed=s)`` seeds it with s + i, exactly as SyncVectorEnv seeds its sub-environments,
and a single environment seeded s + i draws the same numbers episode by episode, so this vector
environment and ``gymnasium.make_vec(..., vectorization_mode="sync")`` give bit-identical
observations, rewards and info numbers for the same seed and actions, and num_envs = 1 equals the
single environment.

Autoreset follows gymnasium 1.x's modes (``autoreset_mode``, said in ``metadata["autoreset_mode"]``)
with SyncVectorEnv's semantics (gymnasium/vector/sync_vector_env.py), so that this environment and
``make_vec(..., vectorization_mode="sync", vector_kwargs={"autoreset_mode": m})`` agree bit for
bit in each mode: NEXT_STEP (the default) resets a sub-environment that truncated at the next call
of :meth:`step`, SAME_STEP in the step it truncates (its last observation and info in
``final_obs`` and ``final_info``), DISABLED never (the caller resets it with
``reset(options={"reset_mask": mask})``, which in every mode resets only the masked
sub-environments and clears their pending autoreset).
"""

from __future__ import annotations

from numbers import Integral
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from .config import CourseKeepingConfig
from .cosim import CoSim
from .course_keeping import RENDER_MODES, check_render_mode, float_actions
from .kernel import all_finite
from .streams import SEED_LIMIT, check_seed


def check_autoreset_mode(autoreset_mode: object) -> AutoresetMode:
    """``autoreset_mode`` as an AutoresetMode (given as one or as its value, as SyncVectorEnv takes it).

    Raises
    ------
    ValueError
        When it is neither, naming the allowed modes.
    """
    if isinstance(autoreset_mode, AutoresetMode):
        return autoreset_mode
    try:
        return AutoresetMode(autoreset_mode)
    except (ValueError, TypeError):
        allowed = ", ".join(f"AutoresetMode.{m.name} ({m.value!r})" for m in AutoresetMode)
        raise ValueError(f"autoreset_mode must be one of {allowed}, got {autoreset_mode!r}") from None


class CourseKeepingVectorEnv(VectorEnv):
    """``num_envs`` course-keeping ships in one batched simulation: the native vector environment.

    ## Description

    The vector form of ``lubberline/CourseKeeping-v0`` (:class:`envs.CourseKeepingEnv`), built on
    Gymnasium's CartPoleVectorEnv pattern: every sub-environment is one ship with its own compass,
    waves and random stream, and all of them are stepped together in one compiled loop instead of one
    Python call per ship, with the same numbers as single environments.
    Sub-environment i is seeded with s + i by ``reset(seed=s)`` (as SyncVectorEnv seeds its
    sub-environments; the streams are those of the single environment, envs.streams), so this
    environment and
    ``gymnasium.make_vec(..., vectorization_mode="sync")`` give bit-identical observations, rewards
    and infos for the same seed and actions, and num_envs = 1 equals the single environment.

    ## Action Space

    ``Box(-1.0, 1.0, (num_envs, 1), float32)``: per sub-environment the rudder command as a
    fraction of the ship's rudder limit, as for the single environment.

    ## Observation Space

    ``Box(low, high, (num_envs, 6), float32)``: per sub-environment the six observations of the
    single environment (compass course error, measured rate of turn, rudder angle, sin and cos of
    the compass heading, measured roll). The infos are a dict of float64 arrays of shape
    (num_envs,) with the single environment's keys, and Gymnasium's ``_key`` masks.

    ## Rewards

    float64 array (num_envs,): per sub-environment minus the step's cost, as for the single
    environment (rad^2 s); 0 in the step that autoresets a sub-environment in NEXT_STEP mode.

    ## Starting State

    As for the single environment, drawn per sub-environment from its own stream.
    ``reset(options={"reset_mask": mask})`` resets only the masked sub-environments (a bool array
    of shape (num_envs,)) and clears their pending autoreset.

    ## Episode End

    No sub-environment terminates. Each is truncated after its episode's length in steps: from
    ``episode_duration`` (s, at ``dt``), ``episode_steps`` or ``max_episode_steps``, whichever is
    given (two that disagree are a ValueError naming both), else 600 s. What follows depends on
    ``autoreset_mode`` (``metadata["autoreset_mode"]``), as in gymnasium's SyncVectorEnv:

    * NEXT_STEP (default): the next call of ``step`` resets the sub-environment (ignoring its
      action) and returns its first observation with reward 0 and terminated = truncated = False.
    * SAME_STEP: the step that truncates it resets it at once; it returns the new episode's first
      observation and reset info, the step's reward and truncated = True, and the last
      observation and info in ``infos["final_obs"]`` (an object array (num_envs,), None for the
      others) and ``infos["final_info"]`` (a dict of arrays with ``_key`` masks), each with its
      mask ``_final_obs``, ``_final_info``.
    * DISABLED: nothing is reset; ``reset(options={"reset_mask": truncated})`` resets it, and
      stepping it before raises a RuntimeError.

    ## Arguments

    Keywords of ``gymnasium.make_vec("lubberline/CourseKeeping-v0", num_envs=...,
    vectorization_mode="vector_entry_point", ...)``:

    * `num_envs`: number of sub-environments (ships), >= 1.
    * `max_episode_steps`: the episode length in steps (gymnasium's name for it; the same as
      `episode_steps`, and beside `episode_duration` or `episode_steps` it must agree with them).
    * `autoreset_mode`: a ``gymnasium.vector.AutoresetMode`` or its value ("NextStep",
      "SameStep", "Disabled"); default NEXT_STEP. ``gymnasium.make_vec`` passes it in its keywords.
    * `render_mode`: None, "human" (sub-environment 0 in a window) or "rgb_array" (a tuple of one
      frame per sub-environment).
    * all keywords of the single environment (`ship`, `field`, `sea_state`, `randomise`, ...);
      randomised quantities are drawn per sub-environment from its own stream.

    ```python
    import envs, gymnasium as gym
    vec = gym.make_vec("lubberline/CourseKeeping-v0", num_envs=1024,
                       vectorization_mode="vector_entry_point")
    same = gym.make_vec("lubberline/CourseKeeping-v0", num_envs=8,
                        vectorization_mode="vector_entry_point",
                        autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    ```

    ## Version History

    * v0: Initial release (lubberline 0.1.0).
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": list(RENDER_MODES), "render_fps": 4, "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = None,
                 render_mode: str | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, **keywords: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, Integral) or num_envs < 1:
            raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
        self.autoreset_mode = check_autoreset_mode(autoreset_mode)
        self.render_mode = check_render_mode(render_mode)
        self.config = CourseKeepingConfig.from_keywords(max_episode_steps=max_episode_steps, **keywords)
        self.num_envs = int(num_envs)
        self.max_episode_steps = self.config.episode_steps
        self._sim = self._simulation(self.config, self.num_envs)
        # the infos' keys: envs.INFO_KEYS, with envs.turns.REFERENCE_INFO_KEYS under a turn, the track's
        # with envs.TrackKeepingVectorEnv's simulation
        self.info_keys = self._sim.info_keys
        self._mask_keys = tuple(f"_{k}" for k in self.info_keys)  # gymnasium's masks of the infos
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.single_observation_space = spaces.Box(self._sim.obs_low, self._sim.obs_high, dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.metadata = dict(self.metadata, render_fps=max(1, round(1.0 / self.config.dt)),
                             autoreset_mode=self.autoreset_mode)
        self._prev_done = np.zeros(self.num_envs, dtype=np.bool_)
        self._pending = False  # whether _prev_done has a True (kept: a step would otherwise look for one)
        self._all = np.arange(self.num_envs, dtype=np.intp)
        self._started = False
        self._last_info: dict[str, NDArray[np.float64]] | None = None
        self._renderer = None
        self._true = np.ones(self.num_envs, dtype=np.bool_)
        self._true.setflags(write=False)

    def _simulation(self, config: CourseKeepingConfig, n: int) -> CoSim:
        """The co-simulation the environment steps (a subclass may give its own)."""
        return CoSim(config, n)

    # -- seeding ---------------------------------------------------------------------------------------
    def _check_seed(self, seed: int | list[int | None] | None) -> int | list[int | None] | None:
        """``seed`` checked (envs.streams: integers 0 <= s < 2**128), before anything changes."""
        if seed is None:
            return None
        if isinstance(seed, Integral) and not isinstance(seed, bool):
            if not 0 <= int(seed) <= SEED_LIMIT - self.num_envs:
                raise ValueError(f"seed must be an integer from 0 to 2**128 - num_envs ({self.num_envs}: "
                                 f"sub-environment i is seeded seed + i), got {seed}")
            return int(seed)
        if isinstance(seed, list | tuple) and len(seed) == self.num_envs:
            return [None if s is None else check_seed(f"seed[{i}]", s) for i, s in enumerate(seed)]
        raise ValueError(f"seed must be None, an int or a list of {self.num_envs} ints or None, got {seed!r}")

    # -- the API ---------------------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
              ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset all sub-environments, or those in ``options["reset_mask"]`` (a bool array (N,)).

        ``seed``: None (each sub-environment starts its stream's next episode; fresh entropy the first
        time), an int s (sub-environment i gets s + i) or a list of N ints (0 <= s < 2**128) or None.
        Returns the full observation batch; the infos hold the reset sub-environments (masks ``_key``
        say which).
        """
        seeds = self._check_seed(seed)
        if options is not None and not isinstance(options, dict):
            raise TypeError(f"options must be None or a dict (its key 'reset_mask' is read, others are "
                            f"ignored), got {options!r}")
        mask = None if options is None else options.get("reset_mask")
        if (mask is not None and isinstance(mask, np.ndarray) and mask.dtype == np.bool_
                and mask.shape == (self.num_envs,) and self._started and not mask.any()):
            # Nothing to reset (as gymnasium's SyncVectorEnv): the current batch, no infos.
            return self._last_obs.copy(), {}
        if isinstance(seed, Integral) and not isinstance(seed, bool):
            super().reset(seed=int(seed))
        if mask is not None:
            if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (self.num_envs,):
                raise ValueError("options['reset_mask'] must be a bool numpy array of shape "
                                 f"({self.num_envs},), got {mask!r}")
            if not self._started and not mask.all():
                raise ValueError("the first reset must reset every sub-environment (reset_mask all True or "
                                 "no mask)")
            rows = np.flatnonzero(mask)
        else:
            rows = self._all
            mask = self._true
        out = self._sim.reset(rows, seeds)
        self._prev_done[rows] = False
        self._pending = bool(self._prev_done.any())
        self._started = True
        if len(rows) == self.num_envs:
            obs = out.observation
            infos = {}
            for k in self.info_keys:
                infos[k] = out.info[k]
                infos[f"_{k}"] = self._true.copy()
            if self.render_mode is not None:  # (kept for render() only)
                self._last_info = {k: v.copy() for k, v in out.info.items()}
        else:
            obs = self._last_obs.copy()
            obs[rows] = out.observation
            infos = {}
            for k in self.info_keys:
                full = np.zeros(self.num_envs)
                full[rows] = out.info[k]
                infos[k] = full
                infos[f"_{k}"] = mask.copy()
                if self._last_info is not None:
                    self._last_info[k][rows] = out.info[k]
        self._last_obs = obs
        if self.render_mode == "human":
            self.render()
        return obs.copy(), infos

    def step(self, actions: NDArray[np.float32]
             ) -> tuple[NDArray[np.float32], NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_],
                        dict[str, Any]]:
        """Step every sub-environment; those that truncated at the last step are reset instead."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        a = float_actions("actions", actions)
        if a.size != self.num_envs:
            raise ValueError(f"actions must hold {self.num_envs} numbers (shape ({self.num_envs}, 1)), "
                             f"got shape {a.shape}")
        a = np.ascontiguousarray(a.reshape(self.num_envs))  # (the compiled step's layout)
        done = self._prev_done
        any_done = self._pending
        if any_done:
            if self.autoreset_mode is AutoresetMode.DISABLED:
                raise RuntimeError(f"sub-environments {np.flatnonzero(done).tolist()} ended at the last "
                                   "step; with autoreset_mode DISABLED reset them with reset(options="
                                   "{'reset_mask': mask}) before stepping them again")
            a = np.where(done, 0.0, a)  # NEXT_STEP: the action of a sub-environment being reset is ignored
        if not all_finite(a):
            raise ValueError(f"actions must be finite, got {actions!r}")
        out = self._sim.step(a)
        obs = out.observation
        reward = out.reward
        terminated = np.zeros(self.num_envs, dtype=np.bool_)
        truncated = self._sim.truncated(self.max_episode_steps)
        info = out.info  # rows of a matrix made for this step: ours to hand out
        infos: dict[str, Any] = {}
        if any_done:  # NEXT_STEP: those that ended at the last step start their next episode instead
            rows = np.flatnonzero(done)
            first = self._sim.reset(rows)
            obs[rows] = first.observation
            reward[rows] = 0.0
            truncated[rows] = False
            for k in self.info_keys:
                info[k][rows] = first.info[k]
        ended = truncated  # (no sub-environment terminates)
        if self.autoreset_mode is AutoresetMode.SAME_STEP and ended.any():
            infos.update(self._reset_same_step(np.flatnonzero(ended), obs, info))
        masks = np.empty((len(self.info_keys), self.num_envs), dtype=np.bool_)  # one allocation, a row each
        masks.fill(True)
        for k, mask_key, m in zip(self.info_keys, self._mask_keys, masks, strict=True):
            infos[k] = info[k]
            infos[mask_key] = m
        # What the next step resets first: NEXT_STEP's pending autoresets, or (DISABLED) what it refuses.
        if self.autoreset_mode is AutoresetMode.SAME_STEP:
            self._prev_done = np.zeros(self.num_envs, dtype=np.bool_)
            self._pending = False
        else:
            self._prev_done = truncated.copy()
            common = self._sim.common_steps  # (all ships' steps since one reset: they end together)
            self._pending = (bool(truncated.any()) if common is None or any_done
                             else common >= self.max_episode_steps)
        self._last_obs = obs
        if self.render_mode is not None:  # what render() draws: a copy the caller cannot change
            self._last_info = {k: v.copy() for k, v in info.items()}
        if self.render_mode == "human":
            self.render()
        return obs.copy(), reward, terminated, truncated, infos

    def _reset_same_step(self, rows: NDArray[np.intp], obs: NDArray[np.float32],
                         info: dict[str, NDArray[np.float64]]) -> dict[str, Any]:
        """SAME_STEP: reset the sub-environments ``rows`` that ended in this step, in place in ``obs``
        and ``info``; return their last observations and infos as SyncVectorEnv gives them.

        ``final_obs`` is an object array (N,) holding each ended sub-environment's last observation
        (None elsewhere), ``final_info`` a dict of the step's info arrays zero elsewhere, each with
        its ``_key`` mask of the ended sub-environments.
        """
        mask = np.zeros(self.num_envs, dtype=np.bool_)
        mask[rows] = True
        final_obs = np.full(self.num_envs, None, dtype=object)
        for i in rows:
            final_obs[i] = obs[i].copy()
        final_info: dict[str, NDArray] = {}
        for k in self.info_keys:
            column = np.zeros(self.num_envs)
            column[rows] = info[k][rows]
            final_info[k] = column
            final_info[f"_{k}"] = mask.copy()
        first = self._sim.reset(rows)
        obs[rows] = first.observation
        for k in self.info_keys:
            info[k][rows] = first.info[k]
        return {"final_obs": final_obs, "_final_obs": mask.copy(), "final_info": final_info,
                "_final_info": mask.copy()}

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:
        """One frame per sub-environment (rgb_array; each (320, 640, 3) uint8, drawn in turn with
        matplotlib, so about 20 ms per ship), or draw sub-environment 0 in a window (human)."""
        from .render import prepare_renderer  # matplotlib only when something is drawn

        self._renderer = prepare_renderer(self.render_mode, self._renderer, self._last_info)
        if self._renderer is None:
            return None
        info = self._last_info
        if self.render_mode == "human":
            self._renderer.draw({k: float(v[0]) for k, v in info.items()})
            return None
        return tuple(self._renderer.draw({k: float(v[i]) for k, v in info.items()})
                     for i in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        """Close the render window, if any."""
        # (getattr: gymnasium < 1.4 closes from __del__ an env whose __init__ refused its keywords.)
        if getattr(self, "_renderer", None) is not None:
            self._renderer.close()
            self._renderer = None
