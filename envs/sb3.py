"""Stable-Baselines3 on the native vector environment: SB3's VecEnv interface over a gymnasium VectorEnv.

Stable-Baselines3 (SB3) trains on its own ``VecEnv`` API and refuses a gymnasium
``VectorEnv``. :class:`SB3VecEnv` gives SB3 that API over a gymnasium 1.x vector environment
that autoresets in ``NEXT_STEP`` mode and accepts a partial reset
``reset(options={"reset_mask": mask})`` -- :class:`envs.CourseKeepingVectorEnv`, or gymnasium's
own SyncVectorEnv -- so that SB3 steps all ships in one batched numpy call instead of one
Python environment per ship (SB3's DummyVecEnv).

SB3's semantics, which differ from gymnasium's (SB3 docs, "Vectorized Environments"):

- ``step`` returns ``(obs, rewards, dones, infos)`` with ``dones = terminated | truncated``;
- reset on done: the observation returned for a finished sub-environment is already the
  first observation of its next episode; its last observation is in
  ``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` is
  ``truncated and not terminated`` (SB3 bootstraps the value of a truncated episode from it);
  the reset's own info is in ``reset_infos[i]``;
- ``infos`` is a list of one dict per sub-environment (gymnasium gives one dict of arrays
  with ``_key`` masks); here a :class:`StepInfos`, a sequence whose dicts read the step's arrays
  when asked, so that a step of a thousand ships builds no thousand dicts;
- ``seed(s)`` takes effect at the next ``reset()``, sub-environment i getting s + i;
- rewards are float32 (as DummyVecEnv's buffer).

Reset on done is done with the vector environment's partial reset: after a step in which
some sub-environments finished, those (and only those) are reset at once with
``reset_mask``; that clears their pending NEXT_STEP autoreset, so the next step steps every
sub-environment with its action. Each sub-environment's random stream then runs as a single
environment's does (step, step, ..., reset, step, ...), so the transitions equal those of
SB3's DummyVecEnv of single environments bit for bit (tests/envs/test_sb3.py).

stable-baselines3 is an optional dependency (``pip install "lubberline[rl]"``); it is imported
here only, never by ``import envs``.

Sources: Stable-Baselines3 2.x, ``common/vec_env/base_vec_env.py`` and ``dummy_vec_env.py``
(the API and the semantics reproduced); Gymnasium 1.x, ``gymnasium.vector.VectorEnv`` and
``AutoresetMode``.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator, Mapping, MutableMapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices
except ImportError as exc:  # pragma: no cover - the [rl] extra is missing
    raise ImportError('envs.sb3 needs stable-baselines3: pip install "lubberline[rl]"') from exc

from .cosim import INFO_KEYS
from .streams import SEED_LIMIT, check_seed
from .vector import CourseKeepingVectorEnv

__all__ = ["InfoRow", "SB3VecEnv", "StepInfos", "info_row", "infos_to_list", "make_sb3_vec_env", "sb3_policy"]


def info_row(infos: dict[str, Any], index: int) -> dict[str, Any]:
    """Sub-environment ``index``'s dict of gymnasium's vector info (a dict of arrays with ``_key`` masks).

    Entry ``k`` is present when its mask ``infos["_k"][index]`` is True (always when there is no
    mask); numpy scalars become Python scalars (float64 -> float exactly), nested dicts are
    converted likewise.

    Parameters
    ----------
    infos : dict
        The info of ``VectorEnv.step`` or ``reset``.
    index : int
        The sub-environment.

    Returns
    -------
    dict
        Its entries.
    """
    out: dict[str, Any] = {}
    for key, value in infos.items():
        if key.startswith("_") and key[1:] in infos:
            continue  # a mask
        mask = infos.get(f"_{key}")
        if mask is not None and not mask[index]:
            continue
        if isinstance(value, dict):
            out[key] = info_row(value, index)
        else:
            item = value[index]
            out[key] = item.item() if isinstance(item, np.generic) else item
    return out


def infos_to_list(infos: dict[str, Any], num_envs: int) -> list[dict[str, Any]]:
    """Gymnasium's vector info (a dict of arrays with ``_key`` masks) as one dict per sub-environment.

    Each dict is :func:`info_row`'s.

    Parameters
    ----------
    infos : dict
        The info of ``VectorEnv.step`` or ``reset``.
    num_envs : int
        Number of sub-environments.

    Returns
    -------
    list of dict
        One dict per sub-environment.
    """
    return [info_row(infos, i) for i in range(num_envs)]


_DELETED = object()
"""Marks an entry deleted from an :class:`InfoRow` (its column stays in the step's arrays)."""


class StepInfos(Sequence):
    """One step's infos as SB3 wants them, a dict per sub-environment, each entry read on access.

    SB3's ``step`` returns a list of one dict per sub-environment; building 1024 dicts of some
    fifteen Python floats every step costs many times the batched step itself. This sequence
    holds the vector environment's info arrays (new arrays each step, gymnasium's contract, so
    nothing is copied) and gives ``infos[i]``, an :class:`InfoRow`: a mutable mapping that reads
    entry ``key`` of sub-environment i from its array when asked (``infos[i].get("episode")`` costs
    a dict lookup, whatever the number of sub-environments) and keeps what is written into it.
    The rows are made on first access and kept, so a row written by a wrapper (VecMonitor,
    VecNormalize) keeps what was written.

    Parameters
    ----------
    infos : dict
        gymnasium's vector info: arrays (or nested dicts of them) with ``_key`` masks.
    num_envs : int
        Number of sub-environments.
    extra : dict, optional
        Further entries, an array (num_envs,) each, present in every row (e.g.
        ``"TimeLimit.truncated"``).
    """

    __slots__ = ("_columns", "_n", "_rows")

    def __init__(self, infos: dict[str, Any], num_envs: int, extra: dict[str, NDArray] | None = None) -> None:
        columns: dict[str, tuple[Any, NDArray[np.bool_] | None]] = {}
        for key, value in infos.items():
            if key.startswith("_") and key[1:] in infos:
                continue  # a mask
            mask = infos.get(f"_{key}")
            columns[key] = (value, mask)  # (read per row when asked: no pass over the masks each step)
        for key, value in (extra or {}).items():
            columns[key] = (value, None)
        self._columns = columns
        self._n = int(num_envs)
        self._rows: dict[int, InfoRow] = {}

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, index: int | slice) -> InfoRow | list[InfoRow]:
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(self._n))]
        i = int(index)
        if i < 0:
            i += self._n
        if not 0 <= i < self._n:
            raise IndexError(f"sub-environment index {index} out of range for {self._n}")
        row = self._rows.get(i)
        if row is None:
            row = self._rows[i] = InfoRow(self._columns, i)
        return row

    def __iter__(self) -> Iterator[InfoRow]:
        rows = self._rows
        for i in range(self._n):
            row = rows.get(i)
            if row is None:
                row = rows[i] = InfoRow(self._columns, i)
            yield row

    def __repr__(self) -> str:
        return repr(list(self))


class InfoRow(MutableMapping):
    """Sub-environment i's info of one step (see :class:`envs.sb3.StepInfos`): a dict read on access.

    Values are Python scalars (numpy scalars converted with ``.item()``, so float64 exactly),
    nested dicts as dicts; written entries are kept in the row. ``copy()`` gives a plain dict.

    Parameters
    ----------
    columns : dict
        Entry name -> (array or nested info dict, mask or None).
    index : int
        The sub-environment.
    """

    __slots__ = ("_columns", "_i", "_own")

    def __init__(self, columns: dict[str, tuple[Any, NDArray[np.bool_] | None]], index: int) -> None:
        self._columns = columns
        self._i = index
        # Entries written into the row (_DELETED marks a deleted column entry); made on the first write,
        # since SB3's per-step scan of every row must stay cheap.
        self._own: dict[str, Any] | None = None

    def _column(self, key: str) -> bool:
        """True when the step's arrays hold ``key`` for this sub-environment."""
        entry = self._columns.get(key)
        return entry is not None and (entry[1] is None or bool(entry[1][self._i]))

    def __getitem__(self, key: str) -> Any:
        own = self._own
        if own is not None and key in own:
            value = own[key]
            if value is _DELETED:
                raise KeyError(key)
            return value
        if not self._column(key):
            raise KeyError(key)
        value = self._columns[key][0]
        if isinstance(value, dict):
            return info_row(value, self._i)
        item = value[self._i]
        return item.item() if isinstance(item, np.generic) else item

    def __setitem__(self, key: str, value: Any) -> None:
        if self._own is None:
            self._own = {}
        self._own[key] = value

    def __delitem__(self, key: str) -> None:
        if key not in self:
            raise KeyError(key)
        if self._column(key):
            self[key] = _DELETED
        else:
            del self._own[key]

    def __iter__(self) -> Iterator[str]:
        own = self._own or {}
        for key in self._columns:
            if key not in own and self._column(key):
                yield key
        for key, value in own.items():
            if value is not _DELETED:
                yield key

    def __len__(self) -> int:
        return sum(1 for _ in self)

    def __contains__(self, key: object) -> bool:
        own = self._own
        if own is not None and key in own:
            return own[key] is not _DELETED
        return isinstance(key, str) and self._column(key)

    def get(self, key: str, default: Any = None) -> Any:
        """``self[key]`` if present, else ``default`` (without raising: SB3 asks every row every step)."""
        if self._own is None and key not in self._columns:
            return default
        return self[key] if key in self else default

    def copy(self) -> dict[str, Any]:
        """The row as a new plain dict."""
        return dict(self)

    def __repr__(self) -> str:
        return repr(dict(self))


class SB3VecEnv(VecEnv):
    """SB3's ``VecEnv`` over a gymnasium ``VectorEnv`` with NEXT_STEP autoreset and partial reset.

    See the module docstring for the semantics. The sub-environments of a natively batched
    vector environment are rows of one simulation, not objects: :meth:`get_attr` returns the
    vector environment's attribute once per requested index, :meth:`set_attr` and
    :meth:`env_method` act on the vector environment as a whole (so they refuse a strict subset
    of indices), and :meth:`env_is_wrapped` is False for every sub-environment (none is wrapped;
    use SB3's ``VecMonitor`` for episode statistics).

    Parameters
    ----------
    venv : gymnasium.vector.VectorEnv
        The vector environment; its ``metadata["autoreset_mode"]`` must be
        ``AutoresetMode.NEXT_STEP`` and its ``reset`` must accept ``options={"reset_mask": mask}``.
        The adapter owns it: :meth:`close` closes it.

    Raises
    ------
    TypeError
        If ``venv`` is not a gymnasium VectorEnv.
    ValueError
        If its autoreset mode is not NEXT_STEP.
    """

    def __init__(self, venv: gym.vector.VectorEnv) -> None:
        if not isinstance(venv, gym.vector.VectorEnv):
            raise TypeError(f"venv must be a gymnasium.vector.VectorEnv, got {type(venv).__name__}")
        mode = venv.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        if mode != AutoresetMode.NEXT_STEP and str(mode) != AutoresetMode.NEXT_STEP.value:
            raise ValueError("venv must autoreset in NEXT_STEP mode, got "
                             f"metadata['autoreset_mode']={mode!r}")
        self.venv = venv
        self._fresh_obs = isinstance(venv, CourseKeepingVectorEnv)
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: NDArray | None = None
        # The latest infos (a step's, the reset infos of the rows that finished in it, and which did):
        # each sub-environment's latest info is what get_images draws.
        self._latest: tuple[Sequence[Mapping[str, Any]], StepInfos | None, NDArray[np.bool_] | None] = (
            [{} for _ in range(self.num_envs)], None, None)
        self._renderer = None

    # -- reset and step --------------------------------------------------------------------------------
    def reset(self) -> NDArray:
        """Reset every sub-environment (seeded as given to ``seed()``, if it was); return the observations."""
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        options = self._options
        if any(options):
            if any(o != options[0] for o in options):
                raise ValueError("a natively batched vector env takes one options dict for all "
                                 f"sub-environments; set_options gave different ones: {options!r}")
            obs, infos = self.venv.reset(seed=seeds, options=dict(options[0]))
        else:
            obs, infos = self.venv.reset(seed=seeds)
        self.reset_infos = infos_to_list(infos, self.num_envs)
        self._latest = (self.reset_infos, None, None)
        self._reset_seeds()
        self._reset_options()
        return np.array(obs, copy=True)

    def step_async(self, actions: NDArray) -> None:
        """Store the actions (shape (N,) + action shape) for :meth:`step_wait`."""
        self._actions = actions

    def step_wait(self) -> tuple[NDArray, NDArray[np.float32], NDArray[np.bool_], StepInfos]:
        """Step all sub-environments; reset those that finished (infos hold their terminal observation).

        The infos are a :class:`envs.sb3.StepInfos`: SB3's list of one dict per sub-environment, each read
        from the step's arrays when accessed.
        """
        if self._actions is None:
            raise RuntimeError("call step_async(actions) before step_wait()")
        actions, self._actions = self._actions, None
        obs, rewards, terminated, truncated, infos = self.venv.step(actions)
        terminated = np.asarray(terminated, dtype=np.bool_)
        truncated = np.asarray(truncated, dtype=np.bool_)
        dones = terminated | truncated
        out = StepInfos(infos, self.num_envs, {"TimeLimit.truncated": truncated & ~terminated})
        self._latest = (out, None, None)
        # The native vector env's observations are a new array each step: ours to change. Another
        # VectorEnv may hand out its own buffer (SyncVectorEnv(copy=False)), which is copied.
        obs = np.asarray(obs) if self._fresh_obs else np.array(obs, copy=True)
        if dones.any():
            rows = np.flatnonzero(dones)
            for i in rows:
                out[i]["terminal_observation"] = obs[i].copy()
            # Reset the finished sub-environments now (SB3's semantics); this clears their pending
            # NEXT_STEP autoreset. Seeds set by seed() wait for the next full reset(), as in DummyVecEnv.
            first, reset_infos = self.venv.reset(options={"reset_mask": dones.copy()})
            resets = StepInfos(reset_infos, self.num_envs)
            obs[rows] = first[rows]
            for i in rows:
                self.reset_infos[i] = resets[i]
            self._latest = (out, resets, dones)
        return obs, np.asarray(rewards, dtype=np.float32), dones, out

    def close(self) -> None:
        """Close the vector environment (and the adapter's renderer)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.venv.close()

    # -- rendering -------------------------------------------------------------------------------------
    def get_images(self) -> Sequence[NDArray[np.uint8] | None]:
        """One rgb frame per sub-environment, of its latest state (render_mode "rgb_array" only).

        For the course-keeping env each frame is drawn from the sub-environment's latest info
        with envs.render; for another vector env, its own ``render()`` (which must give one frame
        per sub-environment).
        """
        if self.render_mode != "rgb_array":
            warnings.warn(f"The render mode is {self.render_mode}, but get_images needs 'rgb_array'",
                          stacklevel=2)
            return [None] * self.num_envs
        infos, resets, dones = self._latest
        latest = [resets[i] if dones is not None and dones[i] else infos[i] for i in range(self.num_envs)]
        if all(set(INFO_KEYS) <= set(info) for info in latest):
            if self._renderer is None:
                from .render import Renderer

                self._renderer = Renderer(human=False)
            return [self._renderer.draw(info) for info in latest]
        frames = self.venv.render()
        if frames is None or len(frames) != self.num_envs:
            count = 0 if frames is None else len(frames)
            raise RuntimeError(f"{type(self.venv).__name__}.render() gave {count} frames for "
                               f"{self.num_envs} sub-environments")
        return list(frames)

    # -- attributes and methods ------------------------------------------------------------------------
    def _indices(self, indices: VecEnvIndices) -> list[int]:
        idx = list(self._get_indices(indices))
        for i in idx:
            if isinstance(i, bool) or not isinstance(i, int | np.integer) or not 0 <= i < self.num_envs:
                raise ValueError(f"indices must be sub-environment numbers in [0, {self.num_envs}), "
                                 f"got {indices!r}")
        return [int(i) for i in idx]

    def _whole(self, indices: VecEnvIndices, what: str) -> list[int]:
        idx = self._indices(indices)
        if sorted(set(idx)) != list(range(self.num_envs)):
            raise ValueError(f"{what} acts on the whole vector environment (its sub-environments are rows "
                             f"of one batched simulation): indices must be None or all of "
                             f"0..{self.num_envs - 1}, got {indices!r}")
        return idx

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The vector environment's attribute ``attr_name``, once per requested sub-environment."""
        value = getattr(self.venv, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set ``attr_name`` on the vector environment (indices None or all sub-environments)."""
        self._whole(indices, "set_attr")
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        """Call the vector environment's method once; its result is returned once per sub-environment."""
        idx = self._whole(indices, "env_method")
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in idx]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """False for every sub-environment: rows of a batched simulation carry no gymnasium wrapper."""
        return [False for _ in self._indices(indices)]


def make_sb3_vec_env(num_envs: int, env_id: str = "lubberline/CourseKeeping-v0",
                     render_mode: str | None = None, seed: int | None = None, **keywords: Any) -> SB3VecEnv:
    """An :class:`SB3VecEnv` over ``gymnasium.make_vec(env_id, num_envs, "vector_entry_point", ...)``.

    Seeded as SB3's ``make_vec_env(env_id, num_envs, seed=seed)`` seeds its DummyVecEnv: the first
    ``reset()`` seeds sub-environment i with ``seed + i`` (SB3's ``VecEnv.seed``), and the action
    space (that of sub-environment 0 in DummyVecEnv) is seeded with ``seed``; so the two give the
    same transitions and the same ``action_space.sample()`` draws.

    Parameters
    ----------
    num_envs : int
        Number of sub-environments (ships).
    env_id : str, optional
        Registered id (default the course-keeping env).
    render_mode : {None, "rgb_array", "human"}, optional
        The vector environment's render mode.
    seed : int, optional
        Seed of sub-environment 0 (a Python or numpy integer, 0 <= seed <= 2**128 - num_envs); None
        (default) leaves the first reset unseeded (fresh entropy).
    **keywords
        The environment's configuration keywords (see envs.CourseKeepingEnv).

    Returns
    -------
    SB3VecEnv
        A Stable-Baselines3 ``VecEnv`` stepping all ships in one batched simulation.

    Raises
    ------
    TypeError, ValueError
        A seed that is not an integer in that range (naming ``seed``), or bad keywords.
    """
    venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        render_mode=render_mode, **keywords)
    vec = SB3VecEnv(venv)
    if seed is not None:
        first = check_seed("seed", seed)
        if first > SEED_LIMIT - vec.num_envs:
            vec.close()
            raise ValueError(f"seed must be at most 2**128 - num_envs ({vec.num_envs}: sub-environment i "
                             f"is seeded seed + i), got {seed}")
        vec.seed(first)
        vec.action_space.seed(first)
    return vec


def sb3_policy(model: Any, *, deterministic: bool = True,
               normalizer: Any | None = None) -> Callable[[NDArray[np.float32]], NDArray[np.float32]]:
    """An SB3 model as a policy for envs.evaluation: observations (N, 6) -> actions (N, 1) float32.

    Parameters
    ----------
    model : stable_baselines3 BaseAlgorithm
        A trained model (anything with ``predict(observation, deterministic=...)``).
    deterministic : bool, optional
        Use the mean action (default) rather than a sample.
    normalizer : stable_baselines3.common.vec_env.VecNormalize, optional
        The observation normalisation the model was trained behind; applied to each observation
        batch (its statistics frozen: ``normalize_obs`` does not update them).

    Returns
    -------
    callable
        Observation batch (N, 6) float32 -> actions (N, 1) float32, fractions of the rudder limit.
    """
    if not callable(getattr(model, "predict", None)):
        raise TypeError(f"model must have a predict(observation, deterministic=...) method, got "
                        f"{type(model).__name__}")
    if normalizer is not None and not callable(getattr(normalizer, "normalize_obs", None)):
        raise TypeError("normalizer must be a VecNormalize (with normalize_obs), got "
                        f"{type(normalizer).__name__}")

    def policy(observation: NDArray[np.float32]) -> NDArray[np.float32]:
        obs = np.asarray(observation, dtype=np.float32)
        if normalizer is not None:
            obs = normalizer.normalize_obs(obs).astype(np.float32)
        action, _ = model.predict(obs, deterministic=deterministic)
        return np.asarray(action, dtype=np.float32).reshape(obs.shape[0], -1)

    return policy
