"""compass: the simulated three-axis electronic compass and its classical analysis.

compass imports nothing else of lubberline: a compass knows nothing of hulls; plant and compass
meet only in envs.
"""

from importlib import metadata as _metadata

from .deviation import (
    DeviationAnalysis,
    PoorlyDeterminedDeviationWarning,
    analyse_deviation,
    coefficient_names,
    exact_deviation,
)
from .field import EarthField, MagneticPoleWarning, body_field_xyz, decimal_year
from .frames import (
    body_to_level,
    body_to_level_xy,
    body_to_level_xyz,
    level_to_body,
    ned_to_body,
    ned_to_body_xyz,
    wrap_angle,
)
from .heading import (
    MODES,
    CompassReading,
    ElectronicCompass,
    compass_heading,
    heading_calibrated,
    heading_gimballed,
    heading_strapdown,
    heading_tilt_compensated,
)
from .magnetism import DeviationCoefficients, ShipMagnetism, poisson_xyz, remove_magnetism_xyz
from .sensors import (
    Inclinometer,
    Magnetometer,
    accelerometer_attitude,
    inclinometer_reading,
    magnetometer_xyz,
)

__all__ = [
    "MODES",
    "CompassReading",
    "DeviationAnalysis",
    "DeviationCoefficients",
    "EarthField",
    "ElectronicCompass",
    "Inclinometer",
    "MagneticPoleWarning",
    "Magnetometer",
    "PoorlyDeterminedDeviationWarning",
    "ShipMagnetism",
    "accelerometer_attitude",
    "analyse_deviation",
    "body_field_xyz",
    "body_to_level",
    "body_to_level_xy",
    "body_to_level_xyz",
    "coefficient_names",
    "compass_heading",
    "decimal_year",
    "exact_deviation",
    "heading_calibrated",
    "heading_gimballed",
    "heading_strapdown",
    "heading_tilt_compensated",
    "inclinometer_reading",
    "level_to_body",
    "magnetometer_xyz",
    "ned_to_body",
    "ned_to_body_xyz",
    "poisson_xyz",
    "remove_magnetism_xyz",
    "wrap_angle",
]

# Estimating the ship's magnetism from a swing, and the generic ellipsoid fit (compass/swing.py,
# compass/ellipsoid.py).
from .ellipsoid import EllipsoidFit, EllipsoidFitError, ellipsoid_fit
from .swing import (
    PARAMETER_NAMES,
    PoorlyConditionedSwingWarning,
    PoorlyFittedSwingWarning,
    SingleHeadingBC,
    SwingFit,
    UnidentifiableSwingError,
    four_heading,
    four_heading_covariance,
    least_squares,
    parameter_vector,
    single_heading_bc,
)

__all__ += [
    "PARAMETER_NAMES",
    "EllipsoidFit",
    "EllipsoidFitError",
    "PoorlyConditionedSwingWarning",
    "PoorlyFittedSwingWarning",
    "SingleHeadingBC",
    "SwingFit",
    "UnidentifiableSwingError",
    "ellipsoid_fit",
    "four_heading",
    "four_heading_covariance",
    "least_squares",
    "parameter_vector",
    "single_heading_bc",
]

try:  # the installed distribution's version (importlib.metadata reads it; nothing heavy is imported)
    __version__: str = _metadata.version("lubberline")
except _metadata.PackageNotFoundError:  # a source tree on sys.path that was never installed
    __version__ = "0+unknown"
