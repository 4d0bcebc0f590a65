"""The setting of the built-in demonstration (``lubberline demo``): a port, a compass card, a sea.

The Mariner (plant preset "mariner") changes course 000 -> 060 deg off Southampton, a busy port
with a steep dip (66 deg), turning at 30 deg/min, in a moderate sea from 150 deg (on the starboard
beam of the new course), reading a tilt-compensated compass with the environments' default
deviation card.
"""

from __future__ import annotations

import math

DEMO_PORT = ("Southampton", 50.8998, -1.4044)
"""The demo's port: name, latitude_deg, longitude_deg."""

DEMO_SHIP = "mariner"
"""The demo's ship (a plant preset)."""

DEMO_COURSE_CHANGE = math.radians(60.0)
"""The demo's course change, rad, from true north."""

DEMO_SEA = "moderate"
"""The demo's sea (a name of plant.sea_states.SEA_STATES)."""

DEMO_WAVES_FROM = math.radians(150.0)
"""Direction the demo's waves come from, rad true."""

DEMO_DT = 1.0
"""The demo's control period, s."""

DEMO_TURN_RATE_DEG_MIN = 30.0
"""The demo's preset rate of turn, deg/min: a cargo ship's usual rate in a course change, well within the
Mariner's 44 deg/min at full rudder (a ship whose rudder allows less turns at four fifths of its rate)."""
