"""The heeling error predicted from roll and pitch: the classical small-angle law.

For a compass on compass heading z, heeled phi (starboard down) and pitched theta (bow up), the
heeling error is to first order in the angles (the theory page 'Heeling error',
docs/theory/heeling-error.md; Admiralty Manual of Navigation)

    heeling error ~ J phi cos z - I theta sin z

with J the heeling and I the pitching coefficient of the ship's magnetism at the place
(:class:`compass.DeviationCoefficients`). Angles in rad.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .magnetism import DeviationCoefficients


def predicted_heeling_error(coefficients: DeviationCoefficients, roll: ArrayLike, pitch: ArrayLike,
                            heading: ArrayLike) -> NDArray[np.float64]:
    """The small-angle heeling error J phi cos z - I theta sin z, rad.

    Parameters
    ----------
    coefficients : compass.DeviationCoefficients
        The ship's magnetism at the place (its J and I).
    roll : array_like
        Roll phi, rad, starboard side down positive.
    pitch : array_like
        Pitch theta, rad, bow up positive.
    heading : array_like
        Compass heading z, rad (broadcast against roll and pitch).

    Returns
    -------
    ndarray
        The predicted heeling error, rad, of the broadcast shape.

    Raises
    ------
    TypeError
        ``coefficients`` not a DeviationCoefficients.
    """
    if not isinstance(coefficients, DeviationCoefficients):
        raise TypeError(f"coefficients must be a compass.DeviationCoefficients, got "
                        f"{type(coefficients).__name__}")
    phi = np.asarray(roll, dtype=np.float64)
    theta = np.asarray(pitch, dtype=np.float64)
    if np.ndim(heading) == 0:  # one heading: libm's cos and sin, as for any Python float
        z = float(heading)
        return coefficients.J * phi * math.cos(z) - coefficients.I * theta * math.sin(z)
    z = np.asarray(heading, dtype=np.float64)
    return coefficients.J * phi * np.cos(z) - coefficients.I * theta * np.sin(z)
