"""Ground truth for issue 31: a "real" arm that differs where a real RX150 does.

The arm: the shipped model with gravity x0.8 (link masses and inertias), a 60 g payload at the
gripper, 0.3 N m static friction on the elbow (0.1 elsewhere, as shipped) and a 15 ms command
delay, recorded in position mode with efforts (``rx150_env.twin.excite.record``: the servo
profile at every physics step, efforts in mA as the xs_sdk publishes them). Parts (``--part``):

* ``combined``: sysid on a dynamic excitation and a static sweep, held out: another dynamic
  log (and another static sweep, replayed).
* ``static``: the static sweep alone (gravity, payload and static friction from held poses).
* ``dynamic``: the dynamic log alone (what it cannot identify is named).
* ``default-profile``: issue 31's perturbed arm (stiffness -15 %, damping +30 %, friction x2,
  10 ms delay) running the excitation on the Interbotix default profile (2.0 / 0.3 s), written
  as ROS 2 bags without timing and read back (the profile times then come from the motion),
  identified with and without the times given.

Prints one JSON object per part. Run: ``python benchmarks/bench_twin_real_arm.py --part
combined`` (minutes; ``--fit`` narrows the groups fitted).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from rx150_env.sim.params import ModelParams
from rx150_env.twin.excite import ExcitationConfig, excitation_commands, record
from rx150_env.twin.sysid import DEFAULT_FIT, identify, replay_error

NOMINAL = ModelParams.nominal()
_FL = list(NOMINAL.frictionloss)
_FL[2] = 0.3
TRUE = NOMINAL.replace(gravity=0.8, payload=0.06, frictionloss=_FL, delay=0.015)
PERTURBED = NOMINAL.replace(
    kp=np.array(NOMINAL.kp) * 0.85,
    kv=np.array(NOMINAL.kv) * 1.3,
    damping=np.array(NOMINAL.damping) * 1.3,
    frictionloss=np.array(NOMINAL.frictionloss) * 2,
    delay=0.010,
)
DYN = {"moving_time": 0.6, "accel_time": 0.2, "period": 0.75}
STATIC = {"moving_time": 1.0, "accel_time": 0.3, "period": 1.0, "kind": "static"}


def _log(arm: ModelParams, duration: float, seed: int, **cfg) -> object:
    cmds = excitation_commands(None, ExcitationConfig(duration=duration, seed=seed, **cfg))
    return record(cmds, float(cmds.time[-1]) + 1.0, params=arm)


def _summary(res, true: ModelParams) -> dict:
    d = res.to_dict()
    x_true = dict(zip(ModelParams.names(), true.to_vector().tolist(), strict=True))
    params = {
        n: {
            "true": x_true[n],
            "identified": p["value"],
            "std": p["std"],
            "fitted": p["fitted"],
        }
        for n, p in d["parameters"].items()
    }
    return {
        "parameters": params,
        "not_identified": d["not_identified"],
        "errors_rms_deg": d["errors_rms_deg"],
        "errors_effort_rms_ma": d["errors_effort_rms_ma"],
        "iterations": d["iterations"],
        "wall_s": d["wall_s"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--part", required=True, choices=["combined", "static", "dynamic", "default-profile"]
    )
    ap.add_argument("--dynamic-s", type=float, default=12.0, help="dynamic log length (s)")
    ap.add_argument("--static-s", type=float, default=32.0, help="static sweep length (s)")
    ap.add_argument("--max-iter", type=int, default=12)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--fit", nargs="+", default=list(DEFAULT_FIT))
    args = ap.parse_args()
    t0 = time.perf_counter()
    kw = {"max_iter": args.max_iter, "nthread": args.threads, "fit": args.fit}
    out: dict = {"part": args.part, "args": vars(args)}
    if args.part in ("combined", "static", "dynamic"):
        dyn = _log(TRUE, args.dynamic_s, 1, **DYN)
        dyn_hold = _log(TRUE, args.dynamic_s, 3, **DYN)
        sweep = _log(TRUE, args.static_s, 5, **STATIC)
        sweep_hold = _log(TRUE, args.static_s, 6, **STATIC)
        fit_logs = {"combined": [dyn, sweep], "static": [sweep], "dynamic": [dyn]}[args.part]
        hold = sweep_hold if args.part == "static" else dyn_hold
        res = identify(fit_logs, holdout=hold, **kw)
        out["fit"] = _summary(res, TRUE)
        other = sweep_hold if args.part != "static" else dyn_hold
        before = replay_error([other], NOMINAL)[0]
        after = replay_error([other], res.params)[0]
        out["second_holdout"] = {
            "log": "static sweep seed 6" if args.part != "static" else "dynamic seed 3",
            "rms_deg": [before.rms_all_deg, after.rms_all_deg],
            "effort_rms_ma": [before.effort_rms_ma, after.effort_rms_ma],
        }
    else:
        from rx150_env.logs import read_log
        from rx150_env.logs.bags import write_bag

        cfg = {"moving_time": 2.0, "accel_time": 0.3, "period": 2.1}
        tmp = Path(tempfile.mkdtemp())
        paths = []
        for seed in (1, 2):
            log = _log(PERTURBED, args.dynamic_s, seed, **cfg)
            # A bag does not record the profile registers: the commands go in untimed.
            paths.append(write_bag(log, tmp / f"bag{seed}", fmt="ros2-sqlite3"))
        untimed = [read_log(p) for p in paths]  # times from the motion (no timing file)
        given = [read_log(p, moving_time=2.0, accel_time=0.3) for p in paths]
        inferred = sorted(
            {
                (float(a), float(b))
                for a, b in zip(
                    untimed[0].commands.moving_time, untimed[0].commands.accel_time, strict=True
                )
            }
        )
        out["inferred_profiles"] = inferred[:10]
        for name, logs in (("no_timing", untimed), ("times_given", given)):
            res = identify(logs[:1], holdout=logs[1], **kw)
            out[name] = _summary(res, PERTURBED)
    out["wall_s"] = time.perf_counter() - t0
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
