"""Episode figures in the report's style, and videos.

* ``plot_trajectory_3d``: the report's Figure 10: recorded end-effector points coloured from
  red (start) to blue (end), the planned path, the waypoints, the arm in its start pose.
* ``plot_tracking``: the report's Figure 11: planned and measured x, y, z against time, the
  error against time, and the estimated lag written on it (no manual shifting).
* ``write_video``: mp4 through imageio-ffmpeg when available, else an animated GIF.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from matplotlib.colors import LinearSegmentedColormap

# The object-oriented API: figures render to files with no pyplot and no global backend, so
# importing this module changes nothing for the caller's own matplotlib use.
from matplotlib.figure import Figure
from numpy.typing import NDArray

from rx150_env.arm.kinematics import NUM_ARM_JOINTS
from rx150_env.rl.evaluation import EpisodeLog
from rx150_env.sim.model import load_model

__all__ = [
    "plot_trajectory_3d",
    "plot_tracking",
    "plot_pick_place_3d",
    "plot_pick_place_distance",
    "arm_points",
    "FIGURE_SIZES",
]

#: Pixel sizes (width, height) of the figures, fixed so tests and docs can rely on them.
FIGURE_SIZES = {"trajectory_3d": (800, 700), "tracking": (1000, 800)}
_DPI = 100
_RED_TO_BLUE = LinearSegmentedColormap.from_list("red_to_blue", ["#d62728", "#1f3fbf"])
_ARM_BODIES = ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_link", "gripper_link")


def arm_points(q: NDArray) -> NDArray:
    """(7, 3) points along the arm at joints ``q`` (5,): base, joint axes, ee_gripper."""
    model = load_model("rx150")
    data = mujoco.MjData(model)
    data.qpos[:NUM_ARM_JOINTS] = q
    mujoco.mj_kinematics(model, data)
    pts = [np.zeros(3)] + [data.body(b).xpos.copy() for b in _ARM_BODIES]
    pts.append(data.site("ee_gripper").xpos.copy())
    return np.array(pts)


def plot_trajectory_3d(log: EpisodeLog, path: str | Path, title: str = "") -> Path:
    """Write the 3-D trajectory figure (``FIGURE_SIZES['trajectory_3d']`` pixels)."""
    if log.mission is None:
        raise ValueError("plot_trajectory_3d needs a Waypoints episode (log.mission is None)")
    w, h = FIGURE_SIZES["trajectory_3d"]
    fig = Figure(figsize=(w / _DPI, h / _DPI), dpi=_DPI)
    ax = fig.add_subplot(projection="3d")
    planned = log.mission.reference(log.times)[0]
    measured = log.measured
    ax.plot(*planned.T, color="0.35", lw=1.5, label="planned path")
    sc = ax.scatter(*measured.T, c=log.times, cmap=_RED_TO_BLUE, s=6, label="recorded (DH FK)")
    wp = log.mission.waypoints
    ax.scatter(*wp.T, s=80, facecolors="none", edgecolors="green", linewidths=2, label="waypoints")
    for i, p in enumerate(wp):
        ax.text(p[0], p[1], p[2] + 0.015 * (1 + (i in (3, 4))), str(i + 1), color="green")
    arm = arm_points(log.joints[0])
    ax.plot(*arm.T, "-o", color="k", lw=3, ms=4, label="arm at start")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    lo = np.minimum(planned.min(0), arm.min(0)) - 0.03
    hi = np.maximum(planned.max(0), arm.max(0)) + 0.03
    span = (hi - lo).max() / 2
    mid = (hi + lo) / 2
    ax.set_xlim(mid[0] - span, mid[0] + span)
    ax.set_ylim(mid[1] - span, mid[1] + span)
    ax.set_zlim(max(0.0, mid[2] - span), mid[2] + span)
    fig.colorbar(sc, ax=ax, shrink=0.6, pad=0.1, label="time [s]")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title or f"Mission '{log.mission.name}': end-effector path")
    fig.savefig(path, dpi=_DPI)
    return Path(path)


def plot_tracking(log: EpisodeLog, path: str | Path, title: str = "") -> Path:
    """Write the tracking figure (``FIGURE_SIZES['tracking']`` pixels)."""
    if log.mission is None or log.score is None:
        raise ValueError("plot_tracking needs a scored Waypoints episode")
    w, h = FIGURE_SIZES["tracking"]
    fig = Figure(figsize=(w / _DPI, h / _DPI), dpi=_DPI)
    axes = fig.subplots(4, 1, sharex=True)
    planned = log.mission.reference(log.times)[0]
    measured = log.measured
    for k, name in enumerate("xyz"):
        ax = axes[k]
        ax.plot(log.times, planned[:, k], color="0.3", lw=1.5, label="planned")
        ax.plot(log.times, measured[:, k], color="#d62728", lw=1.0, ls="--", label="measured (DH)")
        ax.set_ylabel(f"{name} [m]")
        for tw in log.mission.times:
            ax.axvline(tw, color="green", lw=0.5, alpha=0.5)
    axes[0].legend(loc="upper right", fontsize=8)
    err_mm = 1e3 * np.linalg.norm(measured - planned, axis=1)
    s = log.score
    axes[3].plot(log.times, err_mm, color="#1f3fbf", lw=1.0)
    axes[3].axhline(1e3 * s.tolerance_m, color="k", ls=":", lw=0.8, label="waypoint tolerance")
    axes[3].set_ylim(0.0, 1.45 * max(err_mm.max(), 1e3 * s.tolerance_m))
    axes[3].set_ylabel("error [mm]")
    axes[3].set_xlabel("time [s]")
    axes[3].legend(loc="upper right", fontsize=8)
    axes[3].text(
        0.01,
        0.95,
        f"estimated lag {1e3 * s.lag_s:+.0f} ms   RMS {1e3 * s.rms_error_m:.2f} mm   "
        f"max {1e3 * s.max_error_m:.2f} mm   waypoints {s.waypoints_reached}/{s.num_waypoints}",
        transform=axes[3].transAxes,
        va="top",
        fontsize=9,
        bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.7"},
    )
    fig.suptitle(title or f"Mission '{log.mission.name}': planned vs measured")
    fig.savefig(path, dpi=_DPI)
    return Path(path)


def plot_pick_place_3d(
    ee: NDArray, cube: NDArray, target: NDArray, q0: NDArray, path: str | Path, title: str = ""
) -> Path:
    """3-D paths of the end effector and of the cube, with the target (pick-and-place)."""
    w, h = FIGURE_SIZES["trajectory_3d"]
    fig = Figure(figsize=(w / _DPI, h / _DPI), dpi=_DPI)
    ax = fig.add_subplot(projection="3d")
    ax.plot(*ee.T, color="0.35", lw=1.5, label="end effector (DH FK)")
    ax.plot(*cube.T, color="#d62728", lw=2.0, label="cube centre")
    ax.scatter(*cube[0], s=60, color="#d62728", marker="s", label="cube at start")
    ax.scatter(*target, s=120, facecolors="none", edgecolors="green", linewidths=2, label="target")
    arm = arm_points(q0)
    ax.plot(*arm.T, "-o", color="k", lw=3, ms=4, label="arm at start")
    pts = np.vstack([ee, cube, target[None], arm])
    lo, hi = pts.min(0) - 0.03, pts.max(0) + 0.03
    span, mid = (hi - lo).max() / 2, (hi + lo) / 2
    ax.set_xlim(mid[0] - span, mid[0] + span)
    ax.set_ylim(mid[1] - span, mid[1] + span)
    ax.set_zlim(0.0, 2 * span)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m] (table top = 0)")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title or "Pick and place: paths")
    fig.savefig(path, dpi=_DPI)
    return Path(path)


def plot_pick_place_distance(
    times: NDArray,
    distance: NDArray,
    gripper: NDArray,
    threshold: float,
    path: str | Path,
    title: str = "",
) -> Path:
    """Cube-to-target distance and finger opening over an episode (pick-and-place)."""
    w, h = FIGURE_SIZES["tracking"]
    fig = Figure(figsize=(w / _DPI, h / _DPI), dpi=_DPI)
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.plot(times, 1e3 * distance, color="#1f3fbf", lw=1.2)
    top.axhline(1e3 * threshold, color="k", ls=":", lw=0.8, label="success threshold")
    top.set_ylabel("cube to target [mm]")
    top.set_yscale("log")
    top.legend(loc="upper right", fontsize=8)
    bottom.plot(times, 1e3 * gripper, color="#d62728", lw=1.2)
    bottom.set_ylabel("finger position [mm]")
    bottom.set_xlabel("time [s]")
    fig.suptitle(title or "Pick and place: distance to the target")
    fig.savefig(path, dpi=_DPI)
    return Path(path)
