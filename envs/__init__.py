"""envs: the ship-and-compass co-simulation as Gymnasium environments.

``import envs`` registers ``lubberline/CourseKeeping-v0`` with gymnasium, so that::

    gymnasium.make("lubberline/CourseKeeping-v0", **keywords)
    gymnasium.make_vec("lubberline/CourseKeeping-v0", num_envs=1024, vectorization_mode="vector_entry_point")

build a :class:`CourseKeepingEnv` or a :class:`CourseKeepingVectorEnv` (keywords: see
CourseKeepingEnv, and the page 'Environments', docs/environments.md), and its rough-sea variant
``lubberline/CourseKeepingRough-v0`` (:data:`ROUGH_ENV_ID`): the same environment with the
keyword ``sea_state=ROUGH_SEA_STATE`` (Hs 4 m, Tp 10 s, from the default sea's direction), every
other keyword as the default and given the same way. A process that makes them by id without
importing envs (a spawned worker: TorchRL's ``GymEnv(..., num_envs=4)``, gymnasium's AsyncVectorEnv
under "spawn", RLlib's runners) names ``"envs:lubberline/CourseKeeping-v0"``: gymnasium imports the
module before the colon, which registers the ids there. envs imports plant and compass and knows no
controller: a policy (the PD autopilot, an agent) is outside.
"""

from importlib import metadata as _metadata

import gymnasium

from .config import (
    DEFAULT_DEVIATION_CARD,
    DEFAULT_SEA_STATE,
    HEADING_MODES,
    RATE_SOURCES,
    ROUGH_SEA_STATE,
    CourseKeepingConfig,
    Randomisation,
    RateGyro,
    Scenario,
)
from .cosim import INFO_KEYS, CoSim
from .course_keeping import CourseKeepingEnv
from .route import Route
from .track_keeping import TrackKeepingEnv, TrackKeepingVectorEnv
from .turns import DEG_PER_MIN, REFERENCE_INFO_KEYS, TurnReference, achievable_rate, course_schedule
from .vector import CourseKeepingVectorEnv

ENV_ID = "lubberline/CourseKeeping-v0"
"""The registered id."""

TRACK_ENV_ID = "lubberline/TrackKeeping-v0"
"""The track-keeping environment's registered id (envs.TrackKeepingEnv: a position, a current, a route)."""

ROUGH_ENV_ID = "lubberline/CourseKeepingRough-v0"
"""The rough-sea variant's registered id: ENV_ID with ``sea_state=ROUGH_SEA_STATE``."""

MAX_EPISODE_STEPS = 600
"""Steps of the default episode: 600 s (``episode_duration``) at the default dt = 1 s.

The ids register no ``max_episode_steps``: the environment ends its episodes itself, after
``episode_duration`` (or ``episode_steps``, or ``max_episode_steps``) at its ``dt``, so that no
registered TimeLimit ends them at another time (600 registered steps would end an episode of
``dt=0.5`` after 300 s). ``gymnasium.make(id, max_episode_steps=n)`` gives the environment the n of
its TimeLimit (CourseKeepingEnv.match_time_limit), and ``env.spec.max_episode_steps`` says the
length."""

REWARD_THRESHOLD = -9.32
"""``reward_threshold`` of ENV_ID: 1.1 times the mean return (-8.469 rad^2 s) of the PD autopilot
tuned analytically for the default ship and lambda (``autopilot.tune``) over the episodes of seeds
0..999, so a policy has learnt the environment when its mean cost J is within 10 % of the tuned
PD's. Measured by ``python benchmarks/reward_threshold.py``."""

ROUGH_REWARD_THRESHOLD = -10.50
"""``reward_threshold`` of ROUGH_ENV_ID: 1.1 times the same PD's mean return there (-9.549 rad^2 s),
measured alike."""

if ENV_ID not in gymnasium.registry:  # importing twice (or reloading) must not register twice
    gymnasium.register(
        id=ENV_ID,
        entry_point="envs.course_keeping:CourseKeepingEnv",
        vector_entry_point="envs.vector:CourseKeepingVectorEnv",
        reward_threshold=REWARD_THRESHOLD,
    )
if ROUGH_ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ROUGH_ENV_ID,
        entry_point="envs.course_keeping:CourseKeepingEnv",
        vector_entry_point="envs.vector:CourseKeepingVectorEnv",
        reward_threshold=ROUGH_REWARD_THRESHOLD,
        kwargs={"sea_state": ROUGH_SEA_STATE},
    )
if TRACK_ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=TRACK_ENV_ID,
        entry_point="envs.track_keeping:TrackKeepingEnv",
        vector_entry_point="envs.track_keeping:TrackKeepingVectorEnv",
    )

__all__ = [
    "DEFAULT_DEVIATION_CARD",
    "DEFAULT_SEA_STATE",
    "DEG_PER_MIN",
    "ENV_ID",
    "HEADING_MODES",
    "INFO_KEYS",
    "MAX_EPISODE_STEPS",
    "RATE_SOURCES",
    "REFERENCE_INFO_KEYS",
    "REWARD_THRESHOLD",
    "ROUGH_ENV_ID",
    "ROUGH_REWARD_THRESHOLD",
    "ROUGH_SEA_STATE",
    "TRACK_ENV_ID",
    "CoSim",
    "CourseKeepingConfig",
    "CourseKeepingEnv",
    "CourseKeepingVectorEnv",
    "Randomisation",
    "RateGyro",
    "Route",
    "Scenario",
    "TrackKeepingEnv",
    "TrackKeepingVectorEnv",
    "TurnReference",
    "achievable_rate",
    "course_schedule",
]

# Evaluation of any policy (envs.evaluation), and the Stable-Baselines3 adapter (envs.sb3), loaded on
# first use only: stable-baselines3 is the optional extra [rl] and ``import envs`` must not need it.
from .evaluation import Evaluation, evaluate, mean_interval, paired_difference  # noqa: E402

_SB3_NAMES = ("SB3VecEnv", "make_sb3_vec_env", "sb3_policy")


def __getattr__(name: str) -> object:
    """envs.SB3VecEnv, envs.make_sb3_vec_env, envs.sb3_policy: import envs.sb3 (needs stable-baselines3).

    Without stable-baselines3 the name is still there (``hasattr`` is True and raises nothing), as a
    stand-in that raises the ImportError, with the extra to install, when it is called.
    """
    if name in _SB3_NAMES:
        try:
            from . import sb3
        except ImportError as exc:
            return _needs_sb3(name, exc)
        return getattr(sb3, name)
    raise AttributeError(f"module 'envs' has no attribute {name!r}")


def _needs_sb3(name: str, error: ImportError) -> object:
    """A stand-in for ``envs.<name>`` that raises ``error`` (stable-baselines3 is missing) when called.

    SB3VecEnv's is a class that cannot be instantiated, so that ``isinstance(x, envs.SB3VecEnv)`` is
    False instead of an error.
    """
    message = f"envs.{name} needs stable-baselines3, which is not installed: {error}"

    def missing(*args: object, **kwargs: object) -> object:
        raise ImportError(message) from error

    if name == "SB3VecEnv":
        return type(name, (), {"__new__": lambda cls, *a, **k: missing(), "__doc__": message,
                               "__module__": __name__})
    missing.__name__ = missing.__qualname__ = name
    missing.__doc__ = message
    return missing


__all__ += ["Evaluation", "SB3VecEnv", "evaluate", "make_sb3_vec_env", "mean_interval", "paired_difference",
            "sb3_policy"]

try:  # the installed distribution's version (importlib.metadata reads it; nothing heavy is imported)
    __version__: str = _metadata.version("lubberline")
except _metadata.PackageNotFoundError:  # a source tree on sys.path that was never installed
    __version__ = "0+unknown"
