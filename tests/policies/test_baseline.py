"""The scripted baselines, the episode runner and the report figures.

* ``ScriptedBaseline`` (cubic path + IK -> servo targets) on ``RX150Waypoints-v0``: the
  compensated controller meets the tracking targets on the seed mission (including waypoint 2,
  which the report missed) and on random missions; the naive and report controllers are
  measurably worse, which is why the compensation exists.
* Its policy interface: SB3-style ``predict``, reading only the joints and the time from the
  observation, following the env's mission as it changes.
* ``BaselineConfig`` validation, ``ReachBaseline`` on ``RX150Reach-v0`` (state and goal modes),
  ``evaluation.run_episode`` / ``summarize`` consistency, and the report's PNG figures.

A whole baseline episode takes well under a second here; episodes shared by several tests are
run once per module.
"""

from __future__ import annotations

import dataclasses
import math
import re

import gymnasium as gym
import numpy as np
import pytest
from matplotlib.image import imread

import rx150_env  # noqa: F401  (registers the ids)
from rx150_env.missions.scoring import score_episode
from rx150_env.policies import (
    COMPENSATED,
    CONTROLLERS,
    INVERSE_DYNAMICS,
    NAIVE,
    REPORT,
    BaselineConfig,
    ControllerModel,
    ReachBaseline,
    ScriptedBaseline,
)
from rx150_env.rl.evaluation import EpisodeLog, run_episode, summarize
from rx150_env.rl.report import FIGURE_SIZES, plot_tracking, plot_trajectory_3d
from rx150_env.sim.model import asset_path

WAYPOINTS = "RX150Waypoints-v0"
REACH = "RX150Reach-v0"
MM = 1e-3
MS = 1e-3
RANDOM_SEEDS = range(100, 120)


def run_seed_mission(config: BaselineConfig) -> EpisodeLog:
    """One episode of the seed mission from ``reset(seed=0)`` with a fresh env and policy."""
    env = gym.make(WAYPOINTS)
    policy = ScriptedBaseline(env, config)
    log = run_episode(env, policy, seed=0, on_reset=policy.reset)
    env.close()
    return log


@pytest.fixture(scope="module")
def seed_logs() -> dict[str, EpisodeLog]:
    """Seed-mission episodes of the compensated, naive and report controllers."""
    return {
        "compensated": run_seed_mission(COMPENSATED),
        "naive": run_seed_mission(NAIVE),
        "report": run_seed_mission(REPORT),
    }


@pytest.fixture(scope="module")
def reach_log() -> EpisodeLog:
    env = gym.make(REACH)
    log = run_episode(env, ReachBaseline(env), seed=0)
    env.close()
    return log


def mid_mission_obs(env: gym.Env, steps: int = 60) -> np.ndarray:
    """An observation ``steps`` control steps into the seed mission (arm moving)."""
    obs, _ = env.reset(seed=0)
    policy = ScriptedBaseline(env)
    for _ in range(steps):
        obs, *_ = env.step(policy.predict(obs)[0])
    return obs


def first_action(env: gym.Env, config: BaselineConfig, obs: np.ndarray) -> np.ndarray:
    """The action of a fresh policy (no warm-start or filter history) for ``obs``."""
    return ScriptedBaseline(env, config).predict(obs)[0]


# --- tracking quality ----------------------------------------------------------------------


def test_compensated_meets_the_targets_on_the_seed_mission(seed_logs):
    log = seed_logs["compensated"]
    s = log.score
    assert s is not None and log.mission.name == "seed"
    assert s.num_waypoints == 5
    errors = np.array(s.waypoint_errors_m)
    assert errors.shape == (5,)
    assert np.all(errors <= 5 * MM), f"waypoint errors {errors / MM} mm"
    assert s.waypoints_reached == 5 and s.success and log.success
    # Waypoint 2 (index 1) is the one the report's fixed-orientation IK missed.
    assert errors[1] <= 5 * MM
    assert s.rms_error_m <= 5 * MM, f"RMS {s.rms_error_m / MM:.2f} mm"
    assert abs(s.lag_s) <= 40 * MS, f"lag {s.lag_s / MS:.1f} ms"
    assert s.max_error_m >= s.rms_error_m


def test_compensated_is_deterministic(seed_logs):
    again = run_seed_mission(COMPENSATED)
    assert again.score == seed_logs["compensated"].score
    np.testing.assert_array_equal(again.joints, seed_logs["compensated"].joints)


def test_compensated_reaches_every_waypoint_of_random_missions():
    env = gym.make(WAYPOINTS, mission="random")
    policy = ScriptedBaseline(env)
    worst = {}
    for seed in RANDOM_SEEDS:
        log = run_episode(env, policy, seed, on_reset=policy.reset)
        assert log.mission.name == "random"
        worst[seed] = max(log.score.waypoint_errors_m)
    env.close()
    bad = {s: round(w / MM, 2) for s, w in worst.items() if not w <= 10 * MM}
    assert not bad, f"worst waypoint error (mm) above 10 mm for seeds {bad}"


def test_naive_is_clearly_worse_than_compensated(seed_logs):
    naive, comp = seed_logs["naive"].score, seed_logs["compensated"].score
    assert naive.rms_error_m > 5 * MM
    assert naive.lag_s > 40 * MS
    assert naive.rms_error_m > 3 * comp.rms_error_m
    assert not naive.success


def test_report_controller_lags_more_than_naive(seed_logs):
    naive, report = seed_logs["naive"].score, seed_logs["report"].score
    assert report.lag_s > naive.lag_s + 0.1  # the 0.3 s command filter adds a lot of delay
    assert report.rms_error_m > naive.rms_error_m


def test_controllers_table_names_the_presets():
    assert CONTROLLERS == {
        "report": REPORT,
        "naive": NAIVE,
        "compensated": COMPENSATED,
        "inverse-dynamics": INVERSE_DYNAMICS,
    }
    assert REPORT.command_filter == pytest.approx(0.3)
    assert NAIVE.lookahead == 0 and NAIVE.warm_start == "sensed"


# --- policy interface ----------------------------------------------------------------------


class RecordingPolicy:
    """Wraps a policy and keeps every ``predict`` result."""

    def __init__(self, policy):
        self.policy = policy
        self.results = []

    def predict(self, obs, deterministic=True):
        out = self.policy.predict(obs, deterministic=deterministic)
        self.results.append(out)
        return out


def test_predict_returns_sb3_style_float32_actions():
    env = gym.make(WAYPOINTS)
    recorder = RecordingPolicy(ScriptedBaseline(env))
    log = run_episode(env, recorder, seed=0)
    assert len(recorder.results) == len(log.times) - 1 == 550
    for out in recorder.results:
        assert isinstance(out, tuple) and len(out) == 2
        action, state = out
        assert state is None
        assert isinstance(action, np.ndarray)
        assert action.dtype == np.float32 and action.shape == (6,)
        assert np.all(np.isfinite(action)) and np.all(np.abs(action) <= 1.0)
        assert env.action_space.contains(action)
    # the extra SB3 arguments are accepted
    obs, _ = env.reset(seed=0)
    action, state = ScriptedBaseline(env).predict(obs, None, None, deterministic=True)
    assert action.shape == (6,) and state is None


@pytest.mark.parametrize("config", [NAIVE, COMPENSATED], ids=["sensed", "reference"])
def test_action_ignores_everything_but_joints_and_time(config):
    env = gym.make(WAYPOINTS)
    obs = mid_mission_obs(env)
    base = first_action(env, config, obs)
    rng = np.random.default_rng(0)
    other = np.r_[5:35, 36:42]  # everything but joint angles (0-4) and phase (35)
    noisy = obs.copy()
    noisy[other] += rng.uniform(-0.5, 0.5, other.size).astype(np.float32)
    np.testing.assert_array_equal(first_action(env, config, noisy), base)
    # the simulator state is never read: scramble it, same observation, same action
    data = env.unwrapped.data
    data.qpos[:5] += 0.3
    data.qvel[:5] = 1.0
    np.testing.assert_array_equal(first_action(env, config, obs), base)
    # the time is read: one control step later along the path gives another action
    later = obs.copy()
    later[35] += np.float32(env.unwrapped.dt / env.unwrapped.mission.duration)
    assert np.abs(first_action(env, config, later) - base).max() > 1e-4


def test_sensed_warm_start_reads_the_observed_joints():
    env = gym.make(WAYPOINTS)
    obs = mid_mission_obs(env)
    tilted = obs.copy()
    tilted[3] += 0.3  # a different sensed wrist_angle: a different preferred gripper pitch
    sensed = [first_action(env, NAIVE, o) for o in (obs, tilted)]
    assert np.abs(sensed[0] - sensed[1]).max() > 1e-2
    # warm-started from its own reference solution instead, the sensed joints do not matter
    reference = [first_action(env, COMPENSATED, o) for o in (obs, tilted)]
    np.testing.assert_array_equal(reference[0], reference[1])


def test_baseline_follows_the_mission_as_it_changes():
    env = gym.make(WAYPOINTS, mission="random")
    policy = ScriptedBaseline(env)  # one policy, never reset by hand
    missions = []
    for seed in (100, 101, 102):
        log = run_episode(env, policy, seed)  # no on_reset: the mission change resets it
        missions.append(log.mission)
        assert log.mission is env.unwrapped.mission
        assert log.score.success, f"seed {seed}: {np.array(log.score.waypoint_errors_m) / MM}"
        assert log.score.rms_error_m <= 5 * MM
    assert missions[0] != missions[1] != missions[2] != missions[0]


def test_a_new_mission_clears_the_filter_state():
    """With the report's command filter, state left over from the previous mission would drag
    the first commands of the next one toward the old path."""
    env = gym.make(WAYPOINTS, mission="random")
    policy = ScriptedBaseline(env, REPORT)
    run_episode(env, policy, seed=100)
    obs, _ = env.reset(seed=101)
    np.testing.assert_array_equal(policy.predict(obs)[0], first_action(env, REPORT, obs))


# --- configuration ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("lookahead", -1.01),
        ("lookahead", 2.5),
        ("lookahead", math.nan),
        ("lookahead", "0.01"),
        ("warm_start", "guess"),
        ("warm_start", None),
        ("command_filter", -0.1),
        ("command_filter", math.nan),
        ("command_filter", True),
        ("lookahead", 1e308),
        ("velocity_feedforward", 1),
        ("gravity_compensation", "yes"),
        ("inverse_dynamics", None),
    ],
)
def test_config_rejects_bad_values_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        BaselineConfig(**{field: value})
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(COMPENSATED, **{field: value})


@pytest.mark.parametrize(
    "kwargs",
    [
        {"lookahead": -1.0},
        {"lookahead": 2.0},
        {"lookahead": 0},
        {"warm_start": "sensed"},
        {"warm_start": "reference"},
        {"command_filter": 0.0},
        {"lookahead": np.float32(0.25)},
        {"command_filter": np.array(0.3)},
        {"velocity_feedforward": np.bool_(True)},
    ],
)
def test_config_accepts_the_valid_range(kwargs):
    cfg = BaselineConfig(**kwargs)
    for key, value in kwargs.items():
        assert getattr(cfg, key) == value
        assert type(getattr(cfg, key)) in (float, bool, str)  # stored as plain Python values


# --- what the controller believes vs what the simulator runs ------------------------------------


def perturb(env: gym.Env) -> None:
    """Change the simulated arm: stiffer servos, heavier links (as randomisation would)."""
    m = env.unwrapped.model
    m.actuator_gainprm[:5, 0] *= 1.3
    m.actuator_biasprm[:5, 1] *= 1.3
    m.body_mass[:] *= 1.5


@pytest.mark.parametrize("env_id", [WAYPOINTS, REACH])
def test_policies_act_on_their_nominal_model_not_the_simulated_one(env_id):
    nominal, perturbed = gym.make(env_id), gym.make(env_id)
    perturb(perturbed)
    make = ScriptedBaseline if env_id == WAYPOINTS else ReachBaseline
    obs, _ = nominal.reset(seed=1)
    a = make(nominal).predict(obs)[0]
    b = make(perturbed).predict(obs)[0]  # the same observation: the same command
    assert np.array_equal(a, b)
    # ... and the default belief is the shipped arm's gains.
    policy = make(perturbed)
    np.testing.assert_array_equal(policy.kp, nominal.unwrapped.robot.kp[:5])
    assert not np.array_equal(policy.kp, perturbed.unwrapped.model.actuator_gainprm[:5, 0])


def test_controller_model_gains_and_model_file_change_the_commands(tmp_path):
    env = gym.make(WAYPOINTS)
    obs, _ = env.reset(seed=0)
    base = ScriptedBaseline(env, COMPENSATED).command(0.5, obs[:5])
    kp = tuple(2 * k for k in env.unwrapped.robot.kp[:5])
    stiff = ScriptedBaseline(env, COMPENSATED, ControllerModel(kp=kp)).command(0.5, obs[:5])
    # Gravity and velocity feed-forward both scale with 1/kp: half the offset from q_ref.
    q_ref = ScriptedBaseline(env, BaselineConfig(lookahead=0.01)).command(0.5, obs[:5])
    np.testing.assert_allclose(stiff[:5] - q_ref[:5], (base[:5] - q_ref[:5]) / 2, atol=1e-12)
    # A model file with every link twice as heavy: twice the gravity compensation.
    text = asset_path("rx150").read_text()
    heavy = re.sub(r'mass="([0-9.e-]+)"', lambda m: f'mass="{2 * float(m.group(1))!r}"', text)
    assert heavy != text
    (tmp_path / "rx150.xml").write_text(heavy)
    (tmp_path / "scene.xml").write_text(asset_path("scene").read_text())
    q0 = ScriptedBaseline(env, BaselineConfig()).command(0.5, obs[:5])[:5]
    gravity = BaselineConfig(gravity_compensation=True)
    g1 = ScriptedBaseline(env, gravity).command(0.5, obs[:5])[:5] - q0
    model = ControllerModel(model_file=tmp_path / "scene.xml")
    g2 = ScriptedBaseline(env, gravity, model).command(0.5, obs[:5])[:5] - q0
    assert np.abs(g1).max() > 1e-3  # gravity matters at this pose
    np.testing.assert_allclose(g2, 2 * g1, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kp": (50.0,) * 4}, r"kp must be None or 5 numbers"),
        ({"kp": (50.0, 50.0, 50.0, 50.0, -1.0)}, r"kp\[4\].*\(0, 10000\]"),
        ({"kv": (True, 1.0, 1.0, 1.0, 1.0)}, r"kv\[0\].*bool"),
        ({"kv": "fast"}, r"kv must be None or 5 numbers"),
        ({"model_file": "/no/such.xml"}, r"model_file must be None or an existing MJCF file"),
    ],
)
def test_controller_model_rejects_bad_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ControllerModel(**kwargs)


def test_controller_model_stores_plain_tuples():
    cm = ControllerModel(kp=np.full(5, 40.0, dtype=np.float32))
    assert cm.kp == (40.0,) * 5 and all(type(k) is float for k in cm.kp)
    assert cm.build().kp.tolist() == [40.0] * 5


def test_scripted_baseline_refuses_a_reach_env():
    env = gym.make(REACH)
    with pytest.raises(ValueError, match="RX150Waypoints-v0"):
        ScriptedBaseline(env)


# --- ReachBaseline ----------------------------------------------------------------------------


def test_reach_baseline_succeeds_on_seeded_episodes():
    env = gym.make(REACH)
    policy = ReachBaseline(env)
    dists = np.array([run_episode(env, policy, seed).final_distance for seed in range(40)])
    env.close()
    assert np.mean(dists < 5 * MM) >= 0.95, f"final distances (mm): {np.round(dists / MM, 2)}"


def test_reach_baseline_works_in_goal_mode():
    state_env, goal_env = gym.make(REACH), gym.make(REACH, obs_mode="goal")
    state_policy, goal_policy = ReachBaseline(state_env), ReachBaseline(goal_env)
    # Same seed, same target: the dict observation gives the very same action.
    obs_s, _ = state_env.reset(seed=3)
    obs_g, _ = goal_env.reset(seed=3)
    assert isinstance(obs_g, dict)
    action, state = goal_policy.predict(obs_g)
    assert action.dtype == np.float32 and action.shape == (6,) and state is None
    np.testing.assert_array_equal(action, state_policy.predict(obs_s)[0])
    logs = [run_episode(goal_env, goal_policy, seed) for seed in range(20)]
    dists = np.array([log.final_distance for log in logs])
    assert np.mean(dists < 5 * MM) >= 0.95, f"final distances (mm): {np.round(dists / MM, 2)}"


# --- run_episode and summarize ------------------------------------------------------------------


def test_run_episode_log_matches_the_env_score(seed_logs):
    log = seed_logs["compensated"]
    assert log.seed == 0
    assert log.times.shape == (551,) and log.joints.shape == (551, 5)
    assert log.times[0] == 0.0 and log.times[-1] == pytest.approx(11.0)
    assert log.measured.shape == (551, 3)
    # The env scores its own joint log; rescoring the runner's log gives the same answer.
    assert score_episode(log.times, log.joints, log.mission) == log.score
    assert log.final_distance is None and log.frames == []
    assert np.isfinite(log.total_reward)


def test_summarize_waypoint_logs_is_consistent():
    env = gym.make(WAYPOINTS, mission="random")
    policy = ScriptedBaseline(env)
    logs = [run_episode(env, policy, seed, on_reset=policy.reset) for seed in (100, 101, 102)]
    scores = [log.score for log in logs]
    out = summarize(logs)
    assert out["episodes"] == 3
    assert out["rms_error_m"] == pytest.approx(np.mean([s.rms_error_m for s in scores]), rel=1e-12)
    assert out["max_error_m"] == pytest.approx(np.mean([s.max_error_m for s in scores]), rel=1e-12)
    assert out["worst_max_error_m"] == max(s.max_error_m for s in scores)
    assert out["worst_waypoint_error_m"] == max(max(s.waypoint_errors_m) for s in scores)
    assert out["lag_s"] == pytest.approx(np.nanmean([s.lag_s for s in scores]), rel=1e-12)
    assert out["waypoints_reached"] == pytest.approx(np.mean([s.waypoints_reached for s in scores]))
    assert out["waypoints_reached_fraction"] == pytest.approx(
        sum(s.waypoints_reached for s in scores) / sum(s.num_waypoints for s in scores)
    )
    assert out["success_rate"] == pytest.approx(np.mean([s.success for s in scores]))
    assert out["mean_return"] == pytest.approx(np.mean([log.total_reward for log in logs]))
    assert "mean_final_distance_m" not in out


def test_summarize_reach_logs_is_consistent():
    env = gym.make(REACH)
    policy = ReachBaseline(env)
    logs = [run_episode(env, policy, seed) for seed in range(6)]
    d = np.array([log.final_distance for log in logs])
    out = summarize(logs)
    assert out["episodes"] == 6
    assert out["success_rate"] == pytest.approx(np.mean(d < 5 * MM))
    assert out["within_10mm_rate"] == pytest.approx(np.mean(d < 10 * MM))
    assert out["mean_final_distance_m"] == pytest.approx(d.mean())
    assert out["median_final_distance_m"] == pytest.approx(np.median(d))
    assert out["mean_return"] == pytest.approx(np.mean([log.total_reward for log in logs]))
    assert "rms_error_m" not in out
    assert all(log.mission is None and log.score is None for log in logs)
    assert out["misses"] == []  # the baseline reaches every target
    # A policy that holds the start pose misses, and each miss says where its target was.
    hold = type("Hold", (), {"predict": lambda self, obs, deterministic=True: (obs[20:26], None)})
    miss = summarize([run_episode(env, hold(), 3)])["misses"]
    target = env.unwrapped.target
    assert len(miss) == 1 and miss[0]["seed"] == 3
    assert miss[0]["target_m"] == target.tolist()
    assert miss[0]["target_azimuth_deg"] == pytest.approx(
        np.degrees(np.arctan2(target[1], target[0]))
    )
    assert miss[0]["final_distance_m"] >= 5 * MM


# --- report figures ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "plot"), [("trajectory_3d", plot_trajectory_3d), ("tracking", plot_tracking)]
)
def test_figures_have_their_fixed_pixel_size(seed_logs, tmp_path, name, plot):
    path = tmp_path / f"{name}.png"
    assert plot(seed_logs["compensated"], path, title="test") == path
    image = imread(path)
    w, h = FIGURE_SIZES[name]
    assert image.shape[:2] == (h, w) and image.shape[2] in (3, 4)
    assert image[..., :3].std() > 0.05, "blank figure"


@pytest.mark.parametrize("plot", [plot_trajectory_3d, plot_tracking])
def test_figures_refuse_a_reach_log(reach_log, tmp_path, plot):
    path = tmp_path / "reach.png"
    with pytest.raises(ValueError, match="Waypoints"):
        plot(reach_log, path)
    assert not path.exists()


def test_tracking_figure_needs_a_score(seed_logs, tmp_path):
    unscored = dataclasses.replace(seed_logs["compensated"], score=None)
    with pytest.raises(ValueError, match="scored"):
        plot_tracking(unscored, tmp_path / "t.png")


@pytest.mark.parametrize("policy", ["waypoints", "reach", "residual"])
def test_scripted_policies_refuse_delta_mode(policy):
    """They output absolute joint targets; in delta mode those would be read as offsets."""
    with pytest.raises(ValueError, match="action_mode='absolute'"):
        if policy == "waypoints":
            ScriptedBaseline(gym.make("RX150Waypoints-v0", action_mode="delta"))
        elif policy == "reach":
            ReachBaseline(gym.make("RX150Reach-v0", action_mode="delta"))
        else:
            gym.make("RX150WaypointsResidual-v0", action_mode="delta")


def test_reach_baseline_holds_one_solution_per_target():
    """Solved once per target: the commanded action never changes within an episode."""
    env = gym.make("RX150Reach-v0")
    policy = ReachBaseline(env)
    obs, _ = env.reset(seed=2_000_023)  # a target where re-solving from the sensed joints drifted
    actions = []
    for _ in range(100):
        action, _ = policy.predict(obs)
        actions.append(action)
        obs, _, _, _, info = env.step(action)
    assert all(np.array_equal(a, actions[0]) for a in actions)
    assert info["distance"] < 0.005


def test_importing_the_report_module_leaves_matplotlib_alone():
    """No side effects on import: no pyplot, no backend switch (the caller's choice stands)."""
    import subprocess
    import sys

    code = (
        "import sys, matplotlib\n"
        "before = dict.__getitem__(matplotlib.rcParams, 'backend')\n"
        "import rx150_env.rl.report, rx150_env.cli.app\n"
        "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'\n"
        "assert dict.__getitem__(matplotlib.rcParams, 'backend') == before, 'backend switched'\n"
        "print('ok')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr
