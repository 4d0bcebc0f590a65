"""Named sea states: the significant wave height and a typical peak period of WMO sea state codes.

Codes 0, 3, 4, 5 and 6 (calm, slight, moderate, rough, very rough): the upper end of each code's
wave-height band (WMO Manual on Codes, code table 3700) with a typical peak period of a fully
developed sea of that height.
"""

from __future__ import annotations

import math

from .waves import SeaState

SEA_STATES: dict[str, tuple[float, float]] = {
    "calm": (0.0, 8.0),
    "slight": (1.0, 5.5),
    "moderate": (2.5, 8.0),
    "rough": (4.0, 10.0),
    "very-rough": (6.0, 12.0),
}
"""Name -> (significant wave height m, peak period s)."""


def named_sea_state(name: str, direction: float = 0.0) -> SeaState:
    """The sea state of a name of :data:`SEA_STATES`, its waves from ``direction``.

    Parameters
    ----------
    name : str
        One of :data:`SEA_STATES`.
    direction : float, optional
        Direction the waves come from, rad true. Default 0.

    Returns
    -------
    plant.SeaState

    Raises
    ------
    ValueError
        An unknown name.
    """
    if not isinstance(name, str) or name not in SEA_STATES:
        raise ValueError(f"name must be one of {list(SEA_STATES)}, got {name!r}")
    hs, tp = SEA_STATES[name]
    if not math.isfinite(direction):
        raise ValueError(f"direction must be finite, got {direction!r}")
    return SeaState(significant_height=hs, peak_period=tp, direction=direction)
