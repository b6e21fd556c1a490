"""``rx150 info``, ``rx150 pose`` and ``rx150 view``: the model, one pose, the viewer."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable

import rx150_env
from rx150_env.cli.common import out_file
from rx150_env.cli.viewer import add_view_arguments, cmd_view_source
from rx150_env.errors import ConfigError, RX150Error, check_number


def _cmd_info(args: argparse.Namespace) -> int:
    import gymnasium
    import mujoco
    import numpy as np

    from rx150_env.arm.kinematics import ee_position

    model = rx150_env.load_model("scene")
    print(f"rx150-env {rx150_env.__version__}  model: {rx150_env.asset_path('scene')}")
    print(
        f"  bodies {model.nbody}  joints {model.njnt}  dofs {model.nv}  actuators {model.nu}  "
        f"mass {sum(model.body_mass):.4f} kg  timestep {model.opt.timestep} s"
    )
    print(
        f"  {'joint':<13} {'type':<6} {'lower':>9} {'upper':>9}  actuator      kp     kv     force"
    )
    for j in range(model.njnt):
        jnt = model.joint(j)
        kind = mujoco.mjtJoint(int(model.jnt_type[j])).name.removeprefix("mjJNT_").lower()
        lo, hi = model.jnt_range[j]
        act = [a for a in range(model.nu) if model.actuator_trnid[a, 0] == j]
        if act:
            a = act[0]
            fr = model.actuator_forcerange[a]
            extra = (
                f"  {model.actuator(a).name:<13} {model.actuator_gainprm[a, 0]:<6.0f} "
                f"{-model.actuator_biasprm[a, 2]:<6.2f} +-{fr[1]:g}"
            )
        else:
            extra = "  (coupled: right = -left)"
        print(f"  {jnt.name:<13} {kind:<6} {lo:>9.4f} {hi:>9.4f}{extra}")
    print("  keyframes: " + ", ".join(model.key(k).name for k in range(model.nkey)))
    print(f"  ee_gripper at q=0 (DH): {np.round(ee_position(np.zeros(5)), 6).tolist()} m")
    print(f"  {'env id':<27} {'task':<10} {'steps':>5} {'success':>8}  entry point")
    for env_id, entry in rx150_env.ENV_SPECS.items():
        print(
            f"  {env_id:<27} {entry.task:<10} {entry.max_episode_steps:>5} "
            f"{1e3 * entry.success_threshold_m:>5.1f} mm  {entry.entry_point}"
        )
    print(
        f"versions: python {sys.version.split()[0]}, mujoco {mujoco.__version__}, "
        f"gymnasium {gymnasium.__version__}, numpy {np.__version__}"
    )
    return 0


def _cmd_pose(args: argparse.Namespace) -> int:
    import numpy as np

    from rx150_env.arm.kinematics import (
        ARM_JOINT_LIMITS,
        ARM_JOINT_NAMES,
        FINGER_LIMITS,
        NUM_ARM_JOINTS,
        ee_position,
    )

    q = np.array(args.q, dtype=float)
    for name, value, (lo, hi) in zip(ARM_JOINT_NAMES, q, ARM_JOINT_LIMITS, strict=True):
        if not lo <= value <= hi:
            raise ConfigError(f"{name} = {value} rad is outside its range [{lo:.4f}, {hi:.4f}] rad")
    if not FINGER_LIMITS[0] <= args.gripper <= FINGER_LIMITS[1]:
        raise ConfigError(
            f"gripper = {args.gripper} m is outside its range "
            f"[{FINGER_LIMITS[0]}, {FINGER_LIMITS[1]}] m"
        )
    if args.out:
        model = rx150_env.load_model("scene")
        # The offscreen buffer of the model bounds the image (MuJoCo fails beyond it).
        check_number(args.width, "--width", 1, model.vis.global_.offwidth, integer=True)
        check_number(args.height, "--height", 1, model.vis.global_.offheight, integer=True)
        out_file(args.out)
    p = ee_position(q)
    print(f"ee_gripper (DH FK): x {p[0]:.6f}  y {p[1]:.6f}  z {p[2]:.6f} m")
    if args.out:
        import mujoco

        from rx150_env.envs.env import DEFAULT_CAMERA_CONFIG

        data = mujoco.MjData(model)
        data.qpos[:NUM_ARM_JOINTS] = q
        data.qpos[5:7] = (args.gripper, -args.gripper)
        mujoco.mj_forward(model, data)
        cam = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(model, cam)
        for key, value in DEFAULT_CAMERA_CONFIG.items():
            setattr(cam, key, value)
        with mujoco.Renderer(model, args.height, args.width) as renderer:
            renderer.update_scene(data, cam)
            image = renderer.render()
        from matplotlib.image import imsave  # no pyplot: no GUI backend is touched

        imsave(args.out, image)
        print(f"wrote {args.out} ({args.width}x{args.height})")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    if args.source is not None:
        return cmd_view_source(args)
    if not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ) and sys.platform.startswith("linux"):
        raise RX150Error(
            "no display found (DISPLAY/WAYLAND_DISPLAY unset); the interactive viewer needs a "
            "screen. Use `rx150 pose --out FILE.png` for headless images."
        )
    import mujoco
    import mujoco.viewer

    model = rx150_env.load_model("scene")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(args.keyframe).id)
    # The viewer's Control panel has one slider per actuator: the report's joint dashboard.
    mujoco.viewer.launch(model, data)
    return 0


def add_parsers(sub: argparse._SubParsersAction, handlers: dict[str, Callable]) -> None:
    """Add this module's subcommands to ``sub`` and their handlers to ``handlers``."""
    sub.add_parser(
        "info",
        help="model summary, joint table and versions",
        description="Print the RX150 model's summary (bodies, joints, actuators, mass, "
        "timestep), its joint table (type, limits, actuator gains and force), the registered "
        "env ids (task, steps, success threshold, entry point) and the versions of Python, "
        "MuJoCo, Gymnasium and NumPy. No options.",
    )
    handlers["info"] = _cmd_info

    p = sub.add_parser("pose", help="show the arm at joint angles: DH position, optional image")
    p.add_argument(
        "--q",
        nargs=5,
        type=float,
        required=True,
        metavar=("WAIST", "SHOULDER", "ELBOW", "WRIST_ANGLE", "WRIST_ROTATE"),
        help="joint angles (rad)",
    )
    p.add_argument("--gripper", type=float, default=0.0195, help="finger position (m)")
    p.add_argument("--out", help="write a rendered PNG here (headless)")
    p.add_argument(
        "--width", type=int, default=640, help="image width with --out (px, default 640)"
    )
    p.add_argument(
        "--height", type=int, default=480, help="image height with --out (px, default 480)"
    )
    handlers["pose"] = _cmd_pose

    p = sub.add_parser(
        "view", help="a run in the browser (rx150 view SOURCE); no SOURCE: the MuJoCo viewer"
    )
    add_view_arguments(p)
    p.add_argument(
        "--keyframe",
        default="home",
        choices=["home", "sleep", "upright"],
        help="no SOURCE: the pose the MuJoCo viewer opens in (default home)",
    )
    handlers["view"] = _cmd_view
