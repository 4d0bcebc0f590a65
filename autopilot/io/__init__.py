"""autopilot.io: the autopilot's data in and out: NMEA 0183 logs (nmea) and a route's sentences
(nmea_route), figures (plots), and the output files' checks and atomic writing (outputs)."""

from .._lazy import lazy_attributes

# Public name -> the module that holds it, imported when the name is first used (PEP 562), so
# that importing the package loads none of its dependencies.
_LAZY = {
    "nmea": ".nmea:module",
    "nmea_route": ".nmea_route:module",
    "outputs": ".outputs:module",
    "plots": ".plots:module",
}

__all__ = sorted(_LAZY)
__getattr__, __dir__ = lazy_attributes(__name__, _LAZY, globals())
