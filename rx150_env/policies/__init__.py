"""Controllers that act on the environments through their observations (SB3-style ``predict``).

* ``ScriptedBaseline`` and its ``BaselineConfig`` presets (``waypoints.py``): the report's
  cubic path + IK controller for ``RX150Waypoints-v0``, with the servo compensations;
* ``ReachBaseline`` (``reach.py``): IK of the target plus gravity compensation;
* ``PickPlaceExpert`` (``pick_place.py``): the scripted pick-and-place expert;
* ``CartesianPickPlaceExpert`` (``pick_place_cartesian.py``): the same task in
  ``action_mode="cartesian"``, a function of the observation (it labels any state: DAgger);
* ``controller_model.py``: what these controllers believe about the arm.

The environments never import this package: the residual env takes its base policy as an
object (``compensated_baseline`` is the one its registration uses).

May import: ``rx150_env.arm``, ``rx150_env.missions``, ``rx150_env.sim``. Never the envs, the RL
layer or the CLI.
"""

from __future__ import annotations

from typing import Any

from rx150_env.policies.controller_model import ControllerModel, NominalArm, servo_torque
from rx150_env.policies.pick_place import ExpertTiming, PickPlaceExpert
from rx150_env.policies.reach import ReachBaseline
from rx150_env.policies.waypoints import (
    COMPENSATED,
    CONTROLLERS,
    INVERSE_DYNAMICS,
    NAIVE,
    REPORT,
    BaselineConfig,
    ScriptedBaseline,
)

__all__ = [
    "ScriptedBaseline",
    "BaselineConfig",
    "NAIVE",
    "REPORT",
    "COMPENSATED",
    "INVERSE_DYNAMICS",
    "CONTROLLERS",
    "ReachBaseline",
    "PickPlaceExpert",
    "ExpertTiming",
    "ControllerModel",
    "NominalArm",
    "servo_torque",
    "compensated_baseline",
]


def compensated_baseline(env: Any) -> ScriptedBaseline:
    """The ``COMPENSATED`` scripted baseline for ``env``: the residual env's default base."""
    return ScriptedBaseline(env, COMPENSATED)
