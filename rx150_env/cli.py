"""The ``rx150`` command line: ``info``, ``baseline``, ``pose``, ``view``, ``train``, ``evaluate``.

Each subcommand imports what it needs when it runs, so ``rx150 --version`` stays instant.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

import rx150_env

__all__ = ["main"]


def _cmd_info(args: argparse.Namespace) -> int:
    import gymnasium
    import mujoco
    import numpy as np

    from rx150_env.kinematics import ee_position

    model = rx150_env.load_model("scene")
    print(f"rx150-env {rx150_env.__version__}  model: {rx150_env.asset_path('scene')}")
    print(
        f"  bodies {model.nbody}  joints {model.njnt}  dofs {model.nv}  actuators {model.nu}  "
        f"mass {sum(model.body_mass):.4f} kg  timestep {model.opt.timestep} s"
    )
    print(f"  {'joint':<13} {'type':<6} {'lower':>9} {'upper':>9}  actuator      kp     kv     force")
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
    print(f"  envs: {', '.join(rx150_env.ENV_SPECS)}")
    print(
        f"versions: python {sys.version.split()[0]}, mujoco {mujoco.__version__}, "
        f"gymnasium {gymnasium.__version__}, numpy {np.__version__}"
    )
    return 0


def _build_parser() -> tuple[argparse.ArgumentParser, dict[str, Callable]]:
    parser = argparse.ArgumentParser(prog="rx150", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"rx150-env {rx150_env.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    handlers: dict[str, Callable] = {}
    sub.add_parser("info", help="model summary, joint table and versions")
    handlers["info"] = _cmd_info
    return parser, handlers


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rx150`` console script."""
    parser, handlers = _build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    return handlers[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
