"""Episode limits of the registered ids: constants the registry and the tasks share.

Kept apart from the task modules so that the registry (imported by the package ``__init__``)
reads them without importing MuJoCo.
"""

from __future__ import annotations

__all__ = ["WAYPOINTS_MAX_EPISODE_STEPS", "PICK_PLACE_MAX_EPISODE_STEPS"]

#: Outer time limit of the waypoint ids (60 s at 50 Hz); a longer mission is refused up front.
WAYPOINTS_MAX_EPISODE_STEPS = 3000
#: 3 s at 50 Hz: the scripted expert finishes in 2.2 s.
PICK_PLACE_MAX_EPISODE_STEPS = 150
