"""Which arm a log is of: another X-series arm's log is never taken as an RX150's.

Three signs say a log is of another arm: a CSV log's header comment declares it
(``# robot_model: wx250s``); its joint states name a joint the RX150 does not have
(``forearm_roll``: the 6-joint WidowX 250 s, ViperX 300 s); or its joints go well beyond the
RX150's ranges (the RX150's servos cannot leave them). Such a log is refused unless the caller
asks to take it as an RX150's (``as_model="rx150"``, ``--as-model rx150`` on ``replay``,
``sysid`` and ``score``, as on ``run-script``): the RX150's joints are then read from it and
the others ignored.

Pure NumPy.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.kinematics import ARM_JOINT_LIMITS, ARM_JOINT_NAMES
from rx150_env.errors import LoadError

__all__ = [
    "MODEL",
    "AS_MODELS",
    "OTHER_ARM_JOINTS",
    "RANGE_MARGIN_RAD",
    "declared_model",
    "check_joint_names",
    "check_model",
]

#: The arm this package models, as Interbotix names it.
MODEL = "rx150"
#: What ``as_model`` may be.
AS_MODELS = (MODEL,)
#: Joints of other X-series arms that the RX150 lacks, and whose arm they say a log is of.
OTHER_ARM_JOINTS = {"forearm_roll": "a 6-joint X-series arm (wx250s, vx250, vx300s)"}
#: How far (rad) beyond the RX150's joint limits a logged joint may go before the log is
#: taken as another arm's (a position servo may overshoot a little; never this much).
RANGE_MARGIN_RAD = 0.1
_HEADER_BYTES = 4096
_DECLARATION = re.compile(r"^#\s*robot_model\s*:\s*([A-Za-z0-9_]+)\s*$")


def _how(as_model: str | None) -> str:
    return "pass --as-model rx150 (as_model='rx150') to take it as an RX150's all the same"


def declared_model(path: str | Path) -> str | None:
    """The robot model a CSV log declares in a header comment (``# robot_model: rx150``)."""
    try:
        with Path(path).open("rb") as f:
            head = f.read(_HEADER_BYTES).decode("utf-8", "replace").removeprefix("\ufeff")
    except OSError:
        return None
    for line in head.splitlines():
        if not line.startswith("#"):
            break
        m = _DECLARATION.match(line.strip())
        if m:
            return m.group(1).lower()
    return None


def check_joint_names(names: list[str], source: str, as_model: str | None) -> None:
    """Refuse joint names that say the log is of another arm (unless ``as_model``)."""
    other = [n for n in names if n in OTHER_ARM_JOINTS]
    if other and as_model is None:
        raise LoadError(
            f"{source}: its joint states name {other}, which the RX150 does not have: a log of "
            f"{OTHER_ARM_JOINTS[other[0]]}, not an RX150's; {_how(as_model)}"
        )


def check_model(
    source: str, q: NDArray[np.float64], declared: str | None, as_model: str | None
) -> None:
    """Refuse a log declared to be, or whose joint ranges say it is, another arm's.

    Raises:
        LoadError: naming the sign and ``--as-model``; or an ``as_model`` not in ``AS_MODELS``.
    """
    if as_model is not None and as_model not in AS_MODELS:
        raise LoadError(f"as_model (--as-model) must be one of {AS_MODELS}; got {as_model!r}")
    if as_model is not None:
        return
    if declared is not None and declared != MODEL:
        raise LoadError(
            f"{source}: declares robot_model {declared!r}, not {MODEL!r}; {_how(as_model)}"
        )
    low = ARM_JOINT_LIMITS[:, 0] - RANGE_MARGIN_RAD
    high = ARM_JOINT_LIMITS[:, 1] + RANGE_MARGIN_RAD
    outside = (q < low) | (q > high)
    if outside.any():
        j = int(np.flatnonzero(outside.any(axis=0))[0])
        value = float(q[outside[:, j], j][0])
        raise LoadError(
            f"{source}: joint {ARM_JOINT_NAMES[j]!r} reaches {value:.3f} rad, beyond the "
            f"RX150's range [{ARM_JOINT_LIMITS[j, 0]:.3f}, {ARM_JOINT_LIMITS[j, 1]:.3f}] rad: a "
            f"log of another arm?; {_how(as_model)}"
        )
