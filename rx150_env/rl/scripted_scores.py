"""The scripted policies measured: the reference points the README and the results quote.

``score_trivial_policies`` (zero, random and hold-still actions: the reward scales' reference
points), ``tune_baseline`` (the compensated baseline's ablation and lookahead sweep, how it was
tuned) and ``score_pickplace_expert`` (the pick-and-place expert's success on held-out seeds).
Each returns the JSON its script in ``agents/`` writes; the scripts only parse and write.
"""

from __future__ import annotations

import platform
import time
from dataclasses import asdict, replace
from typing import Any

import gymnasium as gym
import numpy as np

from rx150_env.policies import NAIVE, REPORT, BaselineConfig, ScriptedBaseline
from rx150_env.rl.evaluation import run_episode, summarize
from rx150_env.rl.rollout import rollout

__all__ = [
    "Zero",
    "Random",
    "Hold",
    "TRIVIAL_SUITES",
    "TRIVIAL_SEED",
    "score_trivial_policies",
    "LOOKAHEADS",
    "score_baseline",
    "tune_baseline",
    "baseline_table",
    "PICK_PLACE_ID",
    "score_pickplace_expert",
]


class Zero:
    """Action 0: every joint at the middle of its range."""

    def predict(self, obs, deterministic=True):  # noqa: ANN001, ANN201
        return np.zeros(6, np.float32), None


class Random:
    """Uniform random actions from a seeded action space."""

    def __init__(self, env: gym.Env) -> None:
        self.space = env.action_space
        self.space.seed(0)

    def predict(self, obs, deterministic=True):  # noqa: ANN001, ANN201
        return self.space.sample(), None


class Hold:
    """Keep commanding the start pose."""

    def __init__(self, env: gym.Env) -> None:
        self.env = env.unwrapped

    def predict(self, obs, deterministic=True):  # noqa: ANN001, ANN201
        action = self.env.robot.ctrl_to_action(self.env.data.ctrl)
        return np.clip(action, -1, 1).astype(np.float32), None


#: (env id, keywords, episodes) of the trivial policies' suites, seeds from ``TRIVIAL_SEED``.
TRIVIAL_SUITES = (
    ("RX150Waypoints-v0", {"mission": "random"}, 10),
    ("RX150Waypoints-v0", {"mission": "seed"}, 1),
    ("RX150Reach-v0", {}, 100),
)
TRIVIAL_SEED = 3_000_000


def score_trivial_policies(echo: Any = print) -> dict[str, Any]:
    """``{"<env id>/<mission>/<policy>": summary}`` of the zero, random and hold policies on
    ``TRIVIAL_SUITES``; ``echo`` hears each summary as it is made (None: silence)."""
    out = {}
    for env_id, kwargs, n in TRIVIAL_SUITES:
        for name, make in (("zero", lambda e: Zero()), ("random", Random), ("hold", Hold)):
            env = gym.make(env_id, **kwargs)
            logs = [run_episode(env, make(env), TRIVIAL_SEED + i) for i in range(n)]
            key = f"{env_id}/{kwargs.get('mission', '')}/{name}"
            out[key] = summarize(logs)
            if echo is not None:
                echo(
                    key,
                    {k: round(v, 4) if isinstance(v, float) else v for k, v in out[key].items()},
                )
    return out


LOOKAHEADS = (0.0, 0.005, 0.01, 0.015, 0.02, 0.03, 0.04)


def score_baseline(config: BaselineConfig, mission: str, seeds: list[int]) -> dict[str, Any]:
    """The summary of the scripted baseline with ``config`` on Waypoints missions."""
    env = gym.make("RX150Waypoints-v0", mission=mission)
    policy = ScriptedBaseline(env, config)
    logs = [run_episode(env, policy, s, on_reset=policy.reset) for s in seeds]
    env.close()
    return summarize(logs)


def tune_baseline(n_random: int = 10) -> dict[str, Any]:
    """The baseline's ablation (each option on its own) and lookahead sweep, each on the seed
    mission and on ``n_random`` random missions (seeds 100..)."""
    seeds = list(range(100, 100 + n_random))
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
    rows = [
        {
            "name": name,
            "config": asdict(cfg),
            "seed": score_baseline(cfg, "seed", [0]),
            "random": score_baseline(cfg, "random", seeds),
        }
        for name, cfg in ablation.items()
    ]
    sweep = []
    for la in LOOKAHEADS:
        for idyn in (False, True):
            cfg = replace(full, lookahead=la, inverse_dynamics=idyn, gravity_compensation=not idyn)
            sweep.append(
                {
                    "lookahead": la,
                    "inverse_dynamics": idyn,
                    "seed": score_baseline(cfg, "seed", [0]),
                    "random": score_baseline(cfg, "random", seeds),
                }
            )
    return {"random_seeds": seeds, "ablation": rows, "lookahead_sweep": sweep}


def baseline_table(result: dict[str, Any]) -> str:
    """``tune_baseline``'s result as the table its script prints (mm, s, fractions)."""
    lines = [
        f"{'configuration':<32} {'seed rms':>8} {'seed max':>8} {'seed lag':>8} "
        f"{'rand rms':>8} {'rand wp':>8}"
    ]
    for r in result["ablation"]:
        s, m = r["seed"], r["random"]
        lines.append(
            f"{r['name']:<32} {1e3 * s['rms_error_m']:>8.2f} {1e3 * s['max_error_m']:>8.2f} "
            f"{1e3 * s['lag_s']:>8.1f} {1e3 * m['rms_error_m']:>8.2f} "
            f"{m['waypoints_reached_fraction']:>8.0%}"
        )
    lines.append("lookahead sweep (mm; seed rms / max | random rms):")
    for r in result["lookahead_sweep"]:
        lines.append(
            f"  {1e3 * r['lookahead']:>4.0f} ms {'ID ' if r['inverse_dynamics'] else 'grav'} "
            f"{1e3 * r['seed']['rms_error_m']:6.2f} {1e3 * r['seed']['max_error_m']:6.2f} | "
            f"{1e3 * r['random']['rms_error_m']:6.2f}"
        )
    return "\n".join(lines)


PICK_PLACE_ID = "RX150PickPlace-v0"


def score_pickplace_expert(
    episodes: int = 500, first_seed: int = 100_000, object_size: float = 0.03
) -> dict[str, Any]:
    """``PickPlaceExpert`` on ``RX150PickPlace-v0`` (default keywords but the cube's size) for
    seeds ``first_seed``, ``first_seed + 1``, ...: the success rate at the registered 2 cm
    threshold on the final step (on in-air and table targets), final distances, the step each
    episode first succeeded at, the failures' seeds, and the wall-clock time."""
    import mujoco

    from rx150_env.policies.pick_place import PickPlaceExpert

    env = gym.make(PICK_PLACE_ID, object_size=object_size)
    expert = PickPlaceExpert(env)
    final, first, in_air, failures = [], [], [], []
    start = time.perf_counter()
    for seed in range(first_seed, first_seed + episodes):
        hit = None
        for step in rollout(env, expert, seed):
            if step.index == 0:
                in_air.append(bool(step.obs["desired_goal"][2] > env.unwrapped.task.half + 1e-6))
            elif hit is None and step.info["is_success"]:
                hit = step.index
            info = step.info
        final.append(info["distance"])
        first.append(hit)
        if not info["is_success"]:
            failures.append(
                {
                    "seed": seed,
                    "final_distance_m": info["distance"],
                    **({"physics_error": info["physics_error"]} if "physics_error" in info else {}),
                }
            )
    wall = time.perf_counter() - start
    env.close()
    d, air = np.array(final), np.array(in_air)
    reached = [f for f in first if f is not None]
    ok = d < env.spec.kwargs.get("distance_threshold", 0.02)
    return {
        "env": PICK_PLACE_ID,
        "policy": "PickPlaceExpert (rx150_env.policies.pick_place), default ExpertTiming",
        "object_size_m": object_size,
        "episodes": episodes,
        "seeds": [first_seed, first_seed + episodes - 1],
        "success_threshold_m": 0.02,
        "success_rate": float(ok.mean()),
        "success_rate_in_air_targets": float(ok[air].mean()) if air.any() else None,
        "success_rate_table_targets": float(ok[~air].mean()) if (~air).any() else None,
        "in_air_fraction": float(air.mean()),
        "final_distance_m": {
            "mean": float(d.mean()),
            "median": float(np.median(d)),
            "p99": float(np.quantile(d, 0.99)),
            "max": float(d.max()),
        },
        "first_success_step": {
            "median": float(np.median(reached)) if reached else None,
            "max": int(max(reached)) if reached else None,
            "episode_steps": int(env.spec.max_episode_steps),
        },
        "failures": failures,
        "wall_s": round(wall, 1),
        "wall_s_per_episode": round(wall / episodes, 4),
        "machine": f"{platform.processor() or platform.machine()}, {platform.python_version()}",
        "mujoco": mujoco.__version__,
    }
