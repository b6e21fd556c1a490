"""How the compensated baseline was tuned: an ablation of its options and a lookahead sweep.

``python agents/tune_baseline.py [--random N] [--out FILE]`` runs each configuration on the
seed mission and on N held-out random missions (seeds 100..) and writes one JSON file (default
``results/baseline_sweep.json``) plus a table on stdout. The README's baseline section quotes it.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, replace
from pathlib import Path

import gymnasium as gym

import rx150_env  # noqa: F401
from rx150_env.policies import NAIVE, REPORT, BaselineConfig, ScriptedBaseline
from rx150_env.rl.evaluation import run_episode, summarize

LOOKAHEADS = (0.0, 0.005, 0.01, 0.015, 0.02, 0.03, 0.04)


def score(config: BaselineConfig, mission: str, seeds: list[int]) -> dict:
    env = gym.make("RX150Waypoints-v0", mission=mission)
    policy = ScriptedBaseline(env, config)
    logs = [run_episode(env, policy, s, on_reset=policy.reset) for s in seeds]
    env.close()
    return summarize(logs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--random", type=int, default=10, help="random missions per config")
    parser.add_argument("--out", default="results/baseline_sweep.json")
    args = parser.parse_args()
    seeds = list(range(100, 100 + args.random))
    full = BaselineConfig(lookahead=0.01, velocity_feedforward=True, gravity_compensation=True)
    ablation = {
        "report (naive + 0.3 s filter)": REPORT,
        "naive": NAIVE,
        "naive, reference warm start": replace(NAIVE, warm_start="reference"),
        "+ lookahead 10 ms": BaselineConfig(lookahead=0.01),
        "+ gravity compensation": BaselineConfig(lookahead=0.01, gravity_compensation=True),
        "+ velocity feed-forward": BaselineConfig(lookahead=0.01, velocity_feedforward=True),
        "compensated (all three)": full,
        "inverse dynamics": replace(full, gravity_compensation=False, inverse_dynamics=True),
    }
    rows = []
    for name, cfg in ablation.items():
        rows.append(
            {
                "name": name,
                "config": asdict(cfg),
                "seed": score(cfg, "seed", [0]),
                "random": score(cfg, "random", seeds),
            }
        )
    sweep = []
    for la in LOOKAHEADS:
        for idyn in (False, True):
            cfg = replace(full, lookahead=la, inverse_dynamics=idyn, gravity_compensation=not idyn)
            sweep.append(
                {
                    "lookahead": la,
                    "inverse_dynamics": idyn,
                    "seed": score(cfg, "seed", [0]),
                    "random": score(cfg, "random", seeds),
                }
            )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(
        json.dumps({"random_seeds": seeds, "ablation": rows, "lookahead_sweep": sweep}, indent=2)
    )
    print(
        f"{'configuration':<32} {'seed rms':>8} {'seed max':>8} {'seed lag':>8} "
        f"{'rand rms':>8} {'rand wp':>8}"
    )
    for r in rows:
        s, m = r["seed"], r["random"]
        print(
            f"{r['name']:<32} {1e3 * s['rms_error_m']:>8.2f} {1e3 * s['max_error_m']:>8.2f} "
            f"{1e3 * s['lag_s']:>8.1f} {1e3 * m['rms_error_m']:>8.2f} "
            f"{m['waypoints_reached_fraction']:>8.0%}"
        )
    print("lookahead sweep (mm; seed rms / max | random rms):")
    for r in sweep:
        print(
            f"  {1e3 * r['lookahead']:>4.0f} ms {'ID ' if r['inverse_dynamics'] else 'grav'} "
            f"{1e3 * r['seed']['rms_error_m']:6.2f} {1e3 * r['seed']['max_error_m']:6.2f} | "
            f"{1e3 * r['random']['rms_error_m']:6.2f}"
        )
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
