"""Benchmark of the simulated Interbotix API: lockstep speed and the cost of an IK move.

Prints one JSON object:

* ``lockstep``: the pick-and-place example (``examples/interbotix/pick_place.py``) through the
  runner (``rx150_env.interbotix.sim.runner.run_script``, lockstep, no log): simulated seconds per
  wall-clock second (best of 3), with the real API's IK and with ours, next to raw
  ``mujoco.mj_step`` on the same model in the same run (a bare ``nstep`` loop, and a Python loop
  that writes ``ctrl`` every step as the driver does while a profile runs). Aim: at least 20x
  real time.
* ``set_ee_pose_components``: wall time of one call (median over 200 reachable targets,
  ``execute=False``: IK, wrap and limit check only) with the real API's IK (modern_robotics) and
  with ours (closed form), next to one raw ``mr.IKinSpace`` from the first seed.
* ``ik_1000_poses``: on 1,000 poses of random joint vectors within the limits, how many each IK
  solves, and where one fails and the other does not.

Run: ``python benchmarks/bench_interbotix.py`` (about 30-60 s).
"""

from __future__ import annotations

import json
import logging
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import modern_robotics as mr
import mujoco
import numpy as np

from rx150_env.arm.kinematics import ARM_JOINT_LIMITS, NUM_ARM_JOINTS
from rx150_env.arm.pose_ik import RX150_M, RX150_SLIST, fk, mr_ik
from rx150_env.interbotix import InterbotixManipulatorXS
from rx150_env.interbotix import angle_manipulation as ang
from rx150_env.interbotix.sim.runner import run_script
from rx150_env.interbotix.sim.session import SimOptions, close_session, open_session
from rx150_env.sim.model import load_model

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "interbotix" / "pick_place.py"
AIM_X_REALTIME = 20.0
SEED = 0


def _machine() -> dict:
    info = {"platform": platform.platform(), "python": platform.python_version()}
    info["mujoco"] = mujoco.__version__
    if hasattr(os, "getloadavg"):
        info["load_average_1m"] = round(os.getloadavg()[0], 2)
    return info


def _raw_step(seconds: float) -> dict:
    model = load_model("scene")
    data = mujoco.MjData(model)
    n = int(seconds / model.opt.timestep)
    t = time.perf_counter()
    mujoco.mj_step(model, data, nstep=n)
    bulk = time.perf_counter() - t
    t = time.perf_counter()
    for k in range(n):
        data.ctrl[:NUM_ARM_JOINTS] = 0.001 * k
        mujoco.mj_step(model, data)
    loop = time.perf_counter() - t
    return {"nstep_x_realtime": seconds / bulk, "python_loop_x_realtime": seconds / loop}


def _lockstep(ik: str, repeats: int = 3) -> dict:
    best = None
    for _ in range(repeats):
        devnull = open(os.devnull, "w")  # noqa: SIM115
        old = sys.stderr
        sys.stderr = devnull
        try:
            t = time.perf_counter()
            res = run_script(EXAMPLE, options=SimOptions(ik=ik), summary=False)
            wall = time.perf_counter() - t
        finally:
            sys.stderr = old
            devnull.close()
        assert res.exit_code == 0
        sim = res.session.clock.now()
        if best is None or wall < best[1]:
            best = (sim, wall)
    sim, wall = best
    return {"sim_seconds": sim, "wall_seconds": wall, "x_realtime": sim / wall}


def _ee_pose_cost(n: int = 200) -> dict:
    open_session(SimOptions(start_pose="home"))
    logging.getLogger("rx150_env.interbotix").setLevel(logging.ERROR)
    bot = InterbotixManipulatorXS("rx150")
    rng = np.random.default_rng(SEED)
    targets = []
    while len(targets) < n:  # reachable components: FK of modest joint vectors
        q = rng.uniform(-0.8, 0.8, 5)
        t = fk(q)
        rpy = np.array([q[4], q[1] + q[2] + q[3]])
        targets.append((t[0, 3], t[1, 3], t[2, 3], rpy[0], rpy[1]))
    out = {}
    for ik in ("modern_robotics", "closed_form"):
        bot.arm.ik = ik
        times, ok = [], 0
        for x, y, z, roll, pitch in targets:
            t = time.perf_counter()
            ok += bot.arm.set_ee_pose_components(
                x=x, y=y, z=z, roll=roll, pitch=pitch, execute=False
            )[1]
            times.append(time.perf_counter() - t)
        out[ik] = {"median_ms": 1e3 * statistics.median(times), "solved": ok, "of": n}
    times = []
    for x, y, z, roll, pitch in targets:
        t_sd = np.identity(4)
        t_sd[:3, :3] = ang.euler_angles_to_rotation_matrix([roll, pitch, np.arctan2(y, x)])
        t_sd[:3, 3] = (x, y, z)
        t = time.perf_counter()
        mr.IKinSpace(RX150_SLIST, RX150_M, t_sd, [0.0] * 5, 0.001, 0.001)
        times.append(time.perf_counter() - t)
    out["raw_IKinSpace_one_seed_median_ms"] = 1e3 * statistics.median(times)
    out["closed_form_speedup"] = (
        out["modern_robotics"]["median_ms"] / out["closed_form"]["median_ms"]
    )
    close_session()
    return out


def _ik_comparison(n: int = 1000) -> dict:
    open_session(SimOptions(start_pose="home"))
    logging.getLogger("rx150_env.interbotix").setLevel(logging.ERROR)
    bot = InterbotixManipulatorXS("rx150")
    rng = np.random.default_rng(SEED)
    q = rng.uniform(ARM_JOINT_LIMITS[:, 0], ARM_JOINT_LIMITS[:, 1], (n, 5))
    ok = {}
    for ik in ("modern_robotics", "closed_form"):
        bot.arm.ik = ik
        ok[ik] = np.array([bot.arm.set_ee_pose_matrix(fk(x), execute=False)[1] for x in q])
    mr_ok, cf_ok = ok["modern_robotics"], ok["closed_form"]
    close_session()
    # Why the real IK misses: Newton-Raphson did not converge from any seed, or it converged to
    # joints that the wrap cannot bring inside the limits (another elbow/wrist branch).
    not_converged = 0
    for x in q[~mr_ok]:
        converged = False
        for g in ([0.0] * 5, [np.radians(-120), 0, 0, 0, 0], [np.radians(120), 0, 0, 0, 0]):
            converged |= mr_ik(fk(x), g)[1]
        not_converged += not converged
    return {
        "poses": n,
        "modern_robotics_solved": int(mr_ok.sum()),
        "closed_form_solved": int(cf_ok.sum()),
        "real_fails_ours_solves": int((~mr_ok & cf_ok).sum()),
        "ours_fails_real_solves": int((mr_ok & ~cf_ok).sum()),
        "both_fail": int((~mr_ok & ~cf_ok).sum()),
        "real_fails_not_converged_in_20_iterations": not_converged,
        "real_fails_converged_outside_limits": int((~mr_ok).sum()) - not_converged,
    }


def main() -> None:
    lock = _lockstep("modern_robotics")
    lock_cf = _lockstep("closed_form")
    raw = _raw_step(lock["sim_seconds"])
    result = {
        "machine": _machine(),
        "lockstep": {
            **lock,
            # The same script with our IK: what the real API's Newton-Raphson costs in lockstep
            # (its wall time does not advance simulated time).
            "x_realtime_with_closed_form_ik": lock_cf["x_realtime"],
            **{f"raw_mj_step_{k}": v for k, v in raw.items()},
            "fraction_of_raw_nstep": lock["x_realtime"] / raw["nstep_x_realtime"],
            "aim_x_realtime": AIM_X_REALTIME,
            "meets_aim": lock["x_realtime"] >= AIM_X_REALTIME,
        },
        "set_ee_pose_components": _ee_pose_cost(),
        "ik_1000_poses": _ik_comparison(),
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
