"""What ``rx150 run-script`` never passes as fine: the arm touching the floor or the table, and
goals a joint did not reach.

A script is checked in the simulator before it meets the real arm: a call that returns True
while the gripper is jammed against the floor, or while the waist stops short of its goal, is
still a script that would hit the real desk. ``ContactMonitor`` records, at every joint-log
sample of the simulated arm, each contact of an arm link with a surface (the floor, the desk);
``missed_goals`` finds, in a joint log, each position goal a joint had time to reach and did
not. ``check_lines`` words both for the run's summary, ``check_report`` for ``checks.json``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import mujoco
import numpy as np

from rx150_env.arm.kinematics import ARM_JOINT_NAMES
from rx150_env.logs import JointLog

__all__ = [
    "SURFACES",
    "GOAL_TOLERANCE_RAD",
    "SETTLE_S",
    "Contact",
    "MissedGoal",
    "ContactMonitor",
    "missed_goals",
    "check_lines",
    "check_report",
    "session_checks",
    "EXIT_CHECKS",
]

#: Geoms of the scenes that the arm must not touch (``assets/scene*.xml``).
SURFACES = ("floor", "table")
#: A goal counts as missed when the joint ends further than this from it (3 degrees: well
#: above the servos' gravity droop, about 1 degree, well below a jammed move's shortfall).
GOAL_TOLERANCE_RAD = math.radians(3.0)
#: Time (s) a joint gets after its profile's moving time before its goal is checked.
SETTLE_S = 0.3


@dataclass(frozen=True)
class Contact:
    """An arm link touching a surface: from ``first_s`` to ``last_s`` (s, simulated), in
    ``samples`` joint-log samples, pressed at most ``max_depth_m`` into it."""

    surface: str
    link: str
    first_s: float
    last_s: float
    samples: int
    max_depth_m: float


@dataclass(frozen=True)
class MissedGoal:
    """A goal sent at ``sent_s`` that ``joint`` had reached at most ``reached_rad`` of by
    ``checked_s`` (its moving time plus ``SETTLE_S`` later, before any newer goal)."""

    joint: str
    goal_rad: float
    reached_rad: float
    sent_s: float
    checked_s: float

    @property
    def short_deg(self) -> float:
        """How far from the goal the joint ended (degrees)."""
        return math.degrees(abs(self.goal_rad - self.reached_rad))


class ContactMonitor:
    """Records the contacts of an arm's links with the scene's surfaces (``SURFACES``)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        m = model
        self._surface = {
            g: m.geom(g).name
            for g in range(m.ngeom)
            if m.geom(g).name in SURFACES and m.geom_bodyid[g] == 0
        }
        # Links of the arm: bodies hanging from the world by joints other than a free one
        # (a cube on the desk is a free body; mocap targets have no collisions).
        free_root = {
            int(m.body_rootid[int(m.jnt_bodyid[j])])
            for j in range(m.njnt)
            if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE
        }
        self._link = {
            b: m.body(b).name
            for b in range(1, m.nbody)
            if int(m.body_rootid[b]) not in free_root and m.body_mocapid[b] < 0
        }
        self._bodyid = m.geom_bodyid
        self._is_surface = np.zeros(m.ngeom, dtype=bool)
        self._is_surface[list(self._surface)] = True
        self._seen: dict[tuple[str, str], list[float]] = {}

    def sample(self, data: mujoco.MjData, t: float) -> None:
        """Record this instant's arm-surface contacts (call once per joint-log sample)."""
        if not data.ncon:
            return
        con = data.contact
        g1, g2 = np.asarray(con.geom1), np.asarray(con.geom2)
        hit = self._is_surface[g1] | self._is_surface[g2]
        if not hit.any():
            return
        for a, b, dist in zip(
            g1[hit].tolist(), g2[hit].tolist(), np.asarray(con.dist)[hit], strict=True
        ):
            surface_geom, other = (a, b) if a in self._surface else (b, a)
            link = self._link.get(int(self._bodyid[other]))
            if link is None:
                continue
            key, depth = (self._surface[surface_geom], link), max(0.0, -float(dist))
            rec = self._seen.get(key)
            if rec is None:
                self._seen[key] = [t, t, 1, depth]
            else:
                if rec[1] != t:
                    rec[1], rec[2] = t, rec[2] + 1
                rec[3] = max(rec[3], depth)

    def contacts(self) -> list[Contact]:
        """Every link-surface pair that touched, in the order they first did."""
        rows = sorted(self._seen.items(), key=lambda kv: kv[1][0])
        return [Contact(s, link, r[0], r[1], int(r[2]), r[3]) for (s, link), r in rows]


def missed_goals(
    log: JointLog, tolerance_rad: float = GOAL_TOLERANCE_RAD, settle_s: float = SETTLE_S
) -> list[MissedGoal]:
    """The position goals of ``log`` that a joint had time to reach and did not.

    A goal is checked ``moving_time + settle_s`` after it was sent, unless a newer goal of
    the same joint came first (a trajectory's intermediate points are passed through, not
    reached) or the log ended; goals of unknown moving time are not checked.
    """
    cmds = log.commands
    if cmds is None or not len(cmds):
        return []
    out = []
    for j in range(len(ARM_JOINT_NAMES)):
        rows = np.flatnonzero(cmds.joint == j)
        for n, i in enumerate(rows):
            due = float(cmds.time[i] + cmds.moving_time[i] + settle_s)
            later = float(cmds.time[rows[n + 1]]) if n + 1 < rows.size else math.inf
            if not math.isfinite(due) or due > min(later, float(log.time[-1])):
                continue
            reached = float(np.interp(due, log.time, log.q[:, j]))
            goal = float(cmds.position[i])
            if abs(reached - goal) > tolerance_rad:
                out.append(MissedGoal(ARM_JOINT_NAMES[j], goal, reached, float(cmds.time[i]), due))
    return sorted(out, key=lambda g: g.sent_s)


def check_lines(contacts: list[Contact], missed: list[MissedGoal], robot: str = "") -> list[str]:
    """One line per contact and per missed goal, for the run's summary."""
    who = f" ({robot})" if robot else ""
    lines = [
        f"the arm{who} touched the {c.surface}: link {c.link!r} at t = {c.first_s:.2f}.."
        f"{c.last_s:.2f} s, pressed up to {1e3 * c.max_depth_m:.1f} mm into it"
        for c in contacts
    ]
    lines += [
        f"joint {g.joint!r}{who} did not reach its goal {math.degrees(g.goal_rad):+.1f} deg "
        f"(sent at t = {g.sent_s:.2f} s): at {math.degrees(g.reached_rad):+.1f} deg by "
        f"t = {g.checked_s:.2f} s, {g.short_deg:.1f} deg short"
        for g in missed
    ]
    return lines


def check_report(contacts: list[Contact], missed: list[MissedGoal]) -> dict[str, Any]:
    """``checks.json``: the contacts and the missed goals (angles in rad and degrees)."""
    return {
        "goal_tolerance_rad": GOAL_TOLERANCE_RAD,
        "settle_s": SETTLE_S,
        "contacts": [asdict(c) for c in contacts],
        "missed_goals": [{**asdict(g), "short_deg": g.short_deg} for g in missed],
    }


#: ``rx150 run-script --strict``'s exit status when the arm touched a surface or missed a goal
#: (and the script itself exited 0); 3-5 are the real arm's faults (``hardware``).
EXIT_CHECKS = 6


def session_checks(drivers: dict[str, Any]) -> tuple[list[str], dict[str, Any]]:
    """The summary lines and ``checks.json`` of every simulated arm of a run (by robot name);
    an arm without a contact monitor (the real one, ``--hardware``) is checked for missed goals
    only."""
    from rx150_env.errors import LoadError

    lines: list[str] = []
    report: dict[str, Any] = {}
    many = len(drivers) > 1
    for name, drv in drivers.items():
        monitor = getattr(drv, "contact_monitor", None)
        contacts = monitor.contacts() if monitor is not None else []
        try:
            missed = missed_goals(drv.joint_log())
        except (LoadError, AttributeError):  # no time passed, or no joint log
            missed = []
        lines += check_lines(contacts, missed, name if many else "")
        report[name] = check_report(contacts, missed)
    return lines, report
