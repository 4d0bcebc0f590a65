"""TrackKeepingEnv and TrackKeepingVectorEnv: the course-keeping ship with a position, a current and a route.

The environments are CourseKeeping's (envs.course_keeping, envs.vector) stepping an
:class:`envs.track_sim.TrackSim` instead of the bare co-simulation: the same ship, compass, waves,
random streams, seeding, truncation and autoreset, with the ship's position integrated after each
step, the active leg switched at its wheel-over point and the ordered course set to its bearing.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .config import CourseKeepingConfig
from .course_keeping import CourseKeepingEnv
from .route import Route
from .track_sim import TrackSettings, TrackSim
from .vector import CourseKeepingVectorEnv

TRACK_KEYWORDS = ("route", "current_speed", "current_from", "cross_track_offset", "turn_radius", "reach",
                  "track_weight", "track_scale")
"""The keywords TrackKeeping adds to CourseKeeping's."""


def _split(keywords: dict[str, Any]) -> dict[str, Any]:
    """Take the track keywords out of ``keywords`` (a route fixes the scenario: set it there)."""
    track = {k: keywords.pop(k) for k in TRACK_KEYWORDS if k in keywords}
    route = track.get("route")
    if isinstance(route, Route):
        if keywords.get("scenario") is not None:
            raise ValueError(f"give either route or scenario: a route starts every episode on its first leg, "
                             f"got scenario={keywords['scenario']!r}")
        keywords["scenario"] = TrackSettings.scenario_of(route)
    return track


class TrackKeepingEnv(CourseKeepingEnv):
    """A ship that follows a track, steered by a policy that reads an electronic compass and its position.

    ## Description

    ``lubberline/CourseKeeping-v0`` (:class:`envs.CourseKeepingEnv`: the ship, its compass, the waves)
    with the ship's position, a current and a route (envs.track_sim). Each episode the ship sails
    either the given ``route`` (from its first waypoint, heading along the first leg) or, without
    one, a straight track of its own: bearing the scenario's ordered course, the ship starting on the
    scenario's initial heading, ``cross_track_offset`` off the track. The current (``current_speed``,
    ``current_from``) is drawn per episode (equal ends fix it). The active leg switches to the next one
    at the wheel-over point, ``turn_radius`` tan(abs(dchi) / 2) + ``reach`` before the waypoint, and the
    ordered course is the active leg's bearing: the course error of observation 0 is measured from it
    (a heading-mode autopilot steers the chart's course by holding it at zero; a track controller
    steers off it to close the cross-track error).

    ## Action Space

    As CourseKeeping: ``Box(-1.0, 1.0, (1,), float32)``, the rudder command / its limit.

    ## Observation Space

    ``Box(low, high, (13,), float32)``: CourseKeeping's six (0 the compass's course error from the
    active leg's bearing, 1 the measured rate of turn, 2 the rudder, 3 and 4 sin and cos of the
    compass heading, 5 the measured roll), then

    | Num | Observation                                                          | Min  | Max | Unit |
    |-----|----------------------------------------------------------------------|------|-----|------|
    | 6   | cross-track error / L (positive: to starboard of the track)           | -50  | 50  |      |
    | 7   | along-track distance from the leg's start waypoint / L               | -100 | 100 |      |
    | 8   | distance to go to the leg's wheel-over point (last leg: its end) / L | -100 | 100 |      |
    | 9   | sin of the course change at the leg's start waypoint (0 on the first) | -1  | 1   |      |
    | 10  | cos of it (1 on the first leg)                                       | -1   | 1   |      |
    | 11  | sin of the course change at the leg's end waypoint (0 on the last)   | -1   | 1   |      |
    | 12  | cos of it (1 on the last leg)                                        | -1   | 1   |      |

    L is ``track_scale`` (default the ship's length, 160.93 m for the Mariner). The position is the
    true one (a GNSS receiver without error): what a track controller needs beside the compass is
    the cross-track error, where the ship is along the leg (to follow the turn onto it, of the size
    9 and 10 give, on the turn's circle) and the way to the next turn and its size.

    ``info`` holds CourseKeeping's keys and ``north``, ``east`` (the position, m, from the route's
    origin or the ship's start), ``cross_track`` (m), ``along_track`` (m along the active leg),
    ``leg`` (the active leg's index), ``waypoints_reached`` (the legs left at their wheel-over
    points, plus 1 once the ship passes the perpendicular at the last waypoint) and ``cost_track``
    (the step's cross-track cost), all floats.

    ## Rewards

    Minus the step's cost: ``-(cost_error + cost_rudder) - cost_track``, with CourseKeeping's cost
    (the true course error from the leg's bearing and the rudder, rad^2 s) and
    ``cost_track = track_weight * integral over the step of (e / L)^2 dt``, e the cross-track error
    (integrated exactly for e linear over the step). Default ``track_weight`` 1: a ship a tenth of
    its length off the track costs 0.01 per second, as much as a course error of 5.7 deg.

    ## Starting State

    On a route the ship starts on its first waypoint (moved across the track by the drawn
    ``cross_track_offset``), heading along the first leg; on a drawn track it starts
    ``cross_track_offset`` off it, on the scenario's initial heading, the track's bearing the
    scenario's ordered course. The rest as CourseKeeping. The track's draws (offset, current speed
    and direction) come from the ship's own counter-based stream (envs.streams), so the same seed
    gives the same trajectory, and a vector environment equals single ones bit for bit.

    ## Episode End

    As CourseKeeping: never terminated, truncated after ``episode_duration`` (passing the last
    waypoint ends nothing: the ship sails on along the last leg's line).

    ## Arguments

    Every keyword of CourseKeepingEnv (``scenario`` only without a route: a route fixes it), and:

    * `route`: an ``envs.Route`` (north/east metres) or None (default: a straight track per episode).
    * `current_speed`: m/s, a number or a (low, high) range drawn uniform (default (0, 0.5));
      below the ship's speed.
    * `current_from`: the direction the current comes FROM, rad, a number or a range (default any).
    * `cross_track_offset`: m, a number or a range (default 0 on a route, +-2 L on a drawn track).
    * `turn_radius`: the preset turn radius of the wheel-over, m (default 1000; at least the radius of
      the ship's steady turn at full rudder).
    * `reach`: the run before the ship turns after the wheel-over, m (default L, the ship's length).
    * `track_weight`: the weight of the cross-track cost (default 1).
    * `track_scale`: L, m (default the ship's length).

    ```python
    import envs, gymnasium as gym
    env = gym.make("lubberline/TrackKeeping-v0", current_speed=0.5)
    ```

    ## Version History

    * v0: Initial release.
    """

    def __init__(self, render_mode: str | None = None, **keywords: Any) -> None:
        self._track_keywords = _split(keywords)
        super().__init__(render_mode=render_mode, **keywords)

    def _simulation(self, config: CourseKeepingConfig, n: int) -> TrackSim:
        self.track = TrackSettings.from_keywords(config, **self._track_keywords)
        return TrackSim(config, self.track, n)

    def step(self, action: NDArray[np.float32]
             ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, float]]:
        """Advance one control period dt with the rudder command ``action`` (fraction of the limit)."""
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, reward - info["cost_track"], terminated, truncated, info


class TrackKeepingVectorEnv(CourseKeepingVectorEnv):
    """``num_envs`` track-keeping ships in one batched simulation: the native vector environment.

    ## Description

    The vector form of ``lubberline/TrackKeeping-v0`` (:class:`envs.TrackKeepingEnv`), as
    :class:`envs.CourseKeepingVectorEnv` is of CourseKeeping, bit for bit equal to
    ``gymnasium.make_vec(..., vectorization_mode="sync")`` for the same seed and actions.

    ## Action Space

    ``Box(-1.0, 1.0, (num_envs, 1), float32)``: per sub-environment the rudder command / its limit.

    ## Observation Space

    ``Box(low, high, (num_envs, 13), float32)``: per sub-environment the single environment's 13
    observations; the infos a dict of float64 arrays (num_envs,) with its keys and ``_key`` masks.

    ## Rewards

    float64 (num_envs,): per sub-environment the single environment's reward (0 in the step that
    autoresets it in NEXT_STEP mode).

    ## Starting State

    As the single environment's, drawn per sub-environment from its own stream.

    ## Episode End

    As CourseKeepingVectorEnv (autoreset modes NEXT_STEP, SAME_STEP, DISABLED).

    ## Arguments

    * `num_envs`, `max_episode_steps`, `autoreset_mode`, `render_mode`: as CourseKeepingVectorEnv.
    * all keywords of the single environment (`route`, `current_speed`, ... and CourseKeeping's).

    ## Version History

    * v0: Initial release.
    """

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = None,
                 render_mode: str | None = None, autoreset_mode: Any = None, **keywords: Any) -> None:
        self._track_keywords = _split(keywords)
        if autoreset_mode is not None:
            keywords["autoreset_mode"] = autoreset_mode
        super().__init__(num_envs=num_envs, max_episode_steps=max_episode_steps, render_mode=render_mode,
                         **keywords)

    def _simulation(self, config: CourseKeepingConfig, n: int) -> TrackSim:
        self.track = TrackSettings.from_keywords(config, **self._track_keywords)
        return TrackSim(config, self.track, n)
