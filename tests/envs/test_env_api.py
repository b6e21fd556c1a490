"""Every registered id against the Gymnasium API: one loop over the registry.

Registration, MujocoEnv-style attributes, the action and observation spaces and the named
layout, bad actions, Gymnasium's and SB3's env checkers (no warnings), determinism, vector
envs, close, pickling, and Gymnasium's wrappers and utilities. A new id in
``rx150_env.registration.ENV_SPECS`` (and each of its ``variants``) runs through all of these
with no edit here. Task-specific behaviour lives in ``test_waypoints.py``, ``test_reach.py``
and ``test_residual.py``; physics divergence in ``test_physics_failure.py``.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import json
import math
import os
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from env_helpers import (
    CONFIG_IDS,
    CONFIGS,
    DELTA_IDS,
    ENV_IDS,
    REACH,
    RESIDUAL,
    WAYPOINTS,
    obs_equal,
    quick_kwargs,
    run_episode,
)

import rx150_env
from rx150_env.registration import ENV_SPECS, TASKS, EnvEntry

# --------------------------------------------------------------------------------------------
# Registration and MujocoEnv-style attributes


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_id_is_registered_from_its_table_entry(env_id):
    entry = ENV_SPECS[env_id]
    assert isinstance(entry, EnvEntry) and entry.id == env_id
    spec = gym.spec(env_id)
    assert spec.entry_point == entry.entry_point
    assert spec.max_episode_steps == entry.max_episode_steps
    assert spec.vector_entry_point == entry.vector_entry_point
    assert spec.kwargs == dict(entry.kwargs)
    assert entry.task in TASKS and entry.metrics == TASKS[entry.task]
    assert entry.baseline_id in ENV_SPECS and 0 < entry.success_threshold_m <= 0.1
    rx150_env.register_envs()  # idempotent
    env = gym.make(env_id)
    assert env.spec.max_episode_steps == entry.max_episode_steps
    # The id's class is the env itself, not a wrapper around another one.
    assert type(env.unwrapped).__name__ == entry.entry_point.split(":")[1]
    env.close()


def test_make_with_module_prefix_in_a_fresh_subprocess():
    code = (
        "import json, sys\n"
        "import gymnasium as gym\n"
        "assert 'rx150_env' not in sys.modules\n"
        "env = gym.make('rx150_env:RX150Waypoints-v0')\n"
        "obs, _ = env.reset(seed=0)\n"
        "obs, r, term, trunc, info = env.step(env.action_space.sample())\n"
        "print(json.dumps({'steps': env.spec.max_episode_steps, 'shape': list(obs.shape),"
        " 'id': env.spec.id}))\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out == {"steps": 3000, "shape": [42], "id": "RX150Waypoints-v0"}


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_unwrapped_exposes_model_data_frame_skip_and_dt(env_id):
    env = gym.make(env_id)
    u = env.unwrapped
    assert isinstance(u.model, mujoco.MjModel)
    assert isinstance(u.data, mujoco.MjData)
    # 10 x 2 ms on the floor scene, 20 x 1 ms on the table scene (PickPlace).
    assert u.frame_skip == round(0.02 / u.model.opt.timestep)
    assert u.dt == pytest.approx(0.02, abs=1e-15)
    assert u.metadata["render_fps"] == 50
    assert u.fullpath.is_file()
    env.close()


# --------------------------------------------------------------------------------------------
# Spaces and the named observation layout


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_action_space_is_a_normalised_float32_box(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    space = env.action_space
    assert isinstance(space, gym.spaces.Box)
    assert space.shape == (6,) and space.dtype == np.float32
    assert np.all(space.low == -1.0) and np.all(space.high == 1.0)
    env.close()


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_observation_is_robot_state_then_task_then_command_blocks(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    u = env.unwrapped
    layout = u.obs_layout
    assert layout == u.robot.state_layout + u.task.obs_layout + u.robot.command_layout
    assert layout.names[:4] == ("joint_pos", "joint_vel", "gripper_pos", "ee_pos")
    assert layout.names[-1] == ("servo_target" if u.robot.action_mode == "delta" else "prev_action")
    space = env.observation_space
    if isinstance(space, gym.spaces.Box):
        assert space.shape == (layout.size,) and space.dtype == np.float32
        obs, _ = env.reset(seed=0)
        split = layout.split(obs)
        assert np.array_equal(split["joint_pos"], u.data.qpos[:5].astype(np.float32))
    else:
        assert all(s.dtype == np.float32 for s in space.spaces.values())
    env.close()


@pytest.mark.parametrize("env_id", DELTA_IDS)
def test_delta_mode_observes_the_servo_targets_and_starts_with_zero_action(env_id):
    """Delta actions add to the targets, so the targets are part of the state (Markov)."""
    env = gym.make(env_id, action_mode="delta")
    obs, _ = env.reset(seed=0)
    u = env.unwrapped
    layout = u.obs_layout
    flat = obs if not isinstance(obs, dict) else obs["observation"]
    lay = layout if not isinstance(obs, dict) else u.task.goal_layout
    assert np.array_equal(flat[lay["prev_action"]], np.zeros(6, np.float32))
    rng = np.random.default_rng(0)
    for _ in range(5):
        expected = u.robot.ctrl_to_action(u.data.ctrl).astype(np.float32)
        assert np.array_equal(flat[lay["servo_target"]], expected)
        obs, *_ = env.step(rng.uniform(-1, 1, 6))
        flat = obs if not isinstance(obs, dict) else obs["observation"]
    env.close()


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_out_of_range_actions_are_clipped(env_id, kwargs):
    big = np.array([5.0, -7.0, 1.5, -1.01, 100.0, -3.0])
    env_a, env_b = gym.make(env_id, **kwargs), gym.make(env_id, **kwargs)
    env_a.reset(seed=3)
    env_b.reset(seed=3)
    out_a = env_a.step(big)
    out_b = env_b.step(np.clip(big, -1, 1))
    assert obs_equal(out_a[0], out_b[0])
    assert out_a[1:] == out_b[1:]
    np.testing.assert_array_equal(env_a.unwrapped.data.ctrl, env_b.unwrapped.data.ctrl)
    env_a.close()
    env_b.close()


BAD_ACTIONS = [
    (np.array([0.0, np.nan, 0, 0, 0, 0]), "NaN or inf"),
    (np.array([0.0, 0, np.inf, 0, 0, 0]), "NaN or inf"),
    (np.array([-np.inf, 0, 0, 0, 0, 0]), "NaN or inf"),
    (np.zeros(5), r"shape \(6,\).*got shape \(5,\)"),
    (np.zeros(7), r"got shape \(7,\)"),
    (np.zeros((2, 6)), r"got shape \(2, 6\)"),
    (np.zeros((6, 1)), r"got shape \(6, 1\)"),
    (0.5, r"got shape \(\)"),
]


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize(("action", "match"), BAD_ACTIONS)
def test_bad_actions_raise_value_error_naming_the_problem(env_id, action, match):
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)
    with pytest.raises(ValueError, match=match):
        env.unwrapped.step(action)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_unknown_reset_options_are_refused(env_id):
    env = gym.make(env_id)
    allowed = env.unwrapped.task.reset_options
    with pytest.raises(ValueError, match=r"reset options: unknown key 'qpos'"):
        env.reset(seed=0, options={"qpos": np.zeros(5)})
    with pytest.raises(ValueError, match="reset options must be None or a dict"):
        env.reset(seed=0, options=["target"])
    env.reset(seed=0, options={})  # empty is fine
    assert all(isinstance(k, str) for k in allowed)
    env.close()


# --------------------------------------------------------------------------------------------
# Checkers and determinism


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_gymnasium_check_env_passes_without_warnings(env_id, kwargs):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, **kwargs).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
    env.close()


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_sb3_check_env_passes_without_warnings(env_id, kwargs):
    pytest.importorskip("stable_baselines3", reason="needs the train extra")
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id, **kwargs).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, warn=True)
    env.close()


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_make_reset_step_close_emit_no_warnings(env_id, kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id, **kwargs)
        env.reset(seed=0)
        for _ in range(3):
            env.step(env.action_space.sample())
        env.close()


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_same_seed_and_actions_give_bit_identical_episodes(env_id, kwargs):
    kwargs = {**quick_kwargs(env_id, 1.0, 0.2), **kwargs}
    actions = np.random.default_rng(0).uniform(-1, 1, (200, 6)).astype(np.float32)
    runs = []
    for _ in range(2):
        env = gym.make(env_id, **kwargs)
        runs.append(run_episode(env, 1234, actions))
        env.close()
    # ... and again on the first env's twin after other episodes: reset(seed) re-seeds fully.
    env = gym.make(env_id, **kwargs)
    run_episode(env, 99, actions[:30])
    runs.append(run_episode(env, 1234, actions))
    env.close()
    a = runs[0]
    assert a["truncated"][-1]
    for b in runs[1:]:
        assert len(a["obs"]) == len(b["obs"])
        assert all(obs_equal(x, y) for x, y in zip(a["obs"], b["obs"], strict=True))
        assert a["rewards"] == b["rewards"]
        assert a["terminated"] == b["terminated"] and a["truncated"] == b["truncated"]
        assert a["infos"] == b["infos"]


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_check_mujoco_reset_state(env_id, kwargs):
    from gymnasium.envs.mujoco.utils import check_mujoco_reset_state

    env = gym.make(env_id, **kwargs)
    check_mujoco_reset_state(env)
    env.close()


# --------------------------------------------------------------------------------------------
# Vector envs, close, pickling


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("mode", ["sync", "async"])
def test_gymnasium_make_vec(env_id, mode):
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode=mode)
    obs, infos = venv.reset(seed=[1, 2])
    space = gym.make(env_id).observation_space
    # Goal-conditioned ids (Dict spaces) batch each key.
    parts = obs if isinstance(obs, dict) else {"": obs}
    shapes = space.spaces if isinstance(space, gym.spaces.Dict) else {"": space}
    for k, part in parts.items():
        assert part.shape == (2, *shapes[k].shape)
        assert not np.array_equal(part[0], part[1])
    for _ in range(5):
        obs, rewards, term, trunc, infos = venv.step(venv.action_space.sample())
    parts = obs if isinstance(obs, dict) else {"": obs}
    assert all(np.isfinite(v).all() for v in parts.values())
    assert rewards.shape == (2,) and np.isfinite(rewards).all()
    assert not term.any()
    venv.close()
    venv.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_subproc_vec_env(env_id):
    pytest.importorskip("stable_baselines3", reason="needs the train extra")
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # The children import the package through the id's module prefix.
    venv = SubprocVecEnv([functools.partial(gym.make, f"rx150_env:{env_id}")] * 2)
    venv.seed(0)
    obs = venv.reset()
    actions = np.stack([venv.action_space.sample() for _ in range(2)])
    for _ in range(5):
        obs, rewards, dones, infos = venv.step(actions)
    space = venv.observation_space
    parts = obs if isinstance(obs, dict) else {"": obs}
    shapes = space.spaces if isinstance(space, gym.spaces.Dict) else {"": space}
    for k, part in parts.items():
        assert part.shape == (2, *shapes[k].shape) and np.isfinite(part).all()
    assert rewards.shape == (2,) and not dones.any()
    assert venv.get_attr("frame_skip") == [gym.make(env_id).unwrapped.frame_skip] * 2
    venv.close()
    venv.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_close_twice_is_safe(env_id):
    env = gym.make(env_id)
    env.close()
    env.close()
    env = gym.make(env_id)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    env.close()
    env.close()
    env.unwrapped.close()


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_env_pickles_and_the_copy_continues_identically(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    env.reset(seed=8)
    for _ in range(5):
        env.step(env.action_space.sample())
    copy = pickle.loads(pickle.dumps(env))
    assert copy.unwrapped is not env.unwrapped
    actions = np.random.default_rng(1).uniform(-1, 1, (10, 6))
    for a in actions:
        out_a, out_b = env.step(a), copy.step(a)
        assert obs_equal(out_a[0], out_b[0]) and out_a[1:] == out_b[1:]
    # The copy owns its own MjData and random generator.
    copy.unwrapped.data.qpos[0] += 0.1
    assert env.unwrapped.data.qpos[0] != copy.unwrapped.data.qpos[0]
    assert copy.reset()[0] is not None
    env.close()
    copy.close()


# --------------------------------------------------------------------------------------------
# Gymnasium's wrappers


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_normalize_observation(env_id):
    from gymnasium.wrappers import FlattenObservation, NormalizeObservation

    env = gym.make(env_id)
    if isinstance(env.observation_space, gym.spaces.Dict):  # goal-conditioned: flatten first
        env = FlattenObservation(env)
    env = NormalizeObservation(env)
    env.reset(seed=0)
    for _ in range(50):
        obs, r, *_ = env.step(env.action_space.sample())
        assert np.isfinite(obs).all() and obs.dtype == np.float32
    assert env.obs_rms.count > 50
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_record_episode_statistics(env_id):
    from gymnasium.wrappers import RecordEpisodeStatistics

    env = RecordEpisodeStatistics(gym.make(env_id, **quick_kwargs(env_id)))
    out = run_episode(env, 0, np.zeros((200, 6), dtype=np.float32))
    info = out["infos"][-1]
    steps = len(out["rewards"])
    assert out["truncated"][-1] and steps <= ENV_SPECS[env_id].max_episode_steps
    assert info["episode"]["l"] == steps
    assert info["episode"]["r"] == pytest.approx(sum(out["rewards"]))
    env.close()


def test_unknown_keyword_is_rejected():
    with pytest.raises(TypeError, match="unexpected keyword argument 'mision'"):
        gym.make("RX150Waypoints-v0", mision="seed")


# --------------------------------------------------------------------------------------------
# Keyword validation over the whole class of inputs, for every numeric keyword of every id


def _entry_class(env_id: str) -> type:
    module, name = ENV_SPECS[env_id].entry_point.split(":")
    return getattr(importlib.import_module(module), name)


def numeric_keywords(env_id: str) -> dict[str, int | float]:
    """Every keyword with a numeric default, from the entry point's class and its bases."""
    found: dict[str, int | float] = {}
    for cls in _entry_class(env_id).__mro__:
        init = cls.__dict__.get("__init__")
        if init is None:
            continue
        for p in inspect.signature(init).parameters.values():
            d = p.default
            if isinstance(d, (int, float)) and not isinstance(d, bool):
                found.setdefault(p.name, d)
    return found


NUMERIC = [(i, k, d) for i in ENV_IDS for k, d in numeric_keywords(i).items()]
NUMERIC_IDS = [f"{i.removeprefix('RX150')}-{k}" for i, k, _ in NUMERIC]


def test_the_keyword_walk_finds_the_robot_task_and_render_keywords():
    names = {i: set(numeric_keywords(i)) for i in ENV_IDS}
    robot = {"frame_skip", "max_delta", "width", "height"}
    assert robot | {"settle_time", "waypoint_bonus", "failure_penalty"} <= names[WAYPOINTS]
    assert robot | {"distance_threshold", "precision_bonus"} <= names[REACH]
    assert names[WAYPOINTS] | {"residual_scale"} <= names[RESIDUAL]


@pytest.mark.parametrize(("env_id", "keyword", "default"), NUMERIC, ids=NUMERIC_IDS)
def test_numeric_keywords_accept_numpy_and_refuse_bool_inf_huge_and_wrong_types(
    env_id, keyword, default
):
    integer = isinstance(default, int)
    accepted = [np.int64(default) if integer else np.float32(default), np.array(default)]
    refused = {
        "bool": True,
        "inf": float("inf"),
        "nan": float("nan"),
        "huge": 10**308 if integer else 1e308,
        "string": str(default),
        "list": [default],
    }
    for value in accepted:
        env = gym.make(env_id, **{keyword: value})
        env.reset(seed=0)
        _, reward, *_ = env.step(np.zeros(6, dtype=np.float32))
        assert math.isfinite(reward)
        env.close()
    for why, value in refused.items():
        with pytest.raises(ValueError, match=keyword) as exc:
            gym.make(env_id, **{keyword: value})
        assert "must be" in str(exc.value), (why, str(exc.value))


@pytest.mark.parametrize(
    ("config", "match"),
    [
        ({"distnce": 1.0}, r"default_camera_config: unknown key 'distnce'"),
        ({"distance": True}, r"distance.*bool"),
        ({"distance": -1.0}, r"distance.*\(0, 100\]"),
        ({"azimuth": float("inf")}, r"azimuth.*finite"),
        ({"lookat": [0.0, 0.1]}, r"lookat.*3 finite numbers"),
        ({"lookat": "origin"}, r"lookat.*3 finite numbers"),
        ({"trackbodyid": 999}, r"trackbodyid.*\[-1, "),
        ({"type": 1.0}, r"type.*an integer"),
        ("front", r"default_camera_config must be a dict"),
    ],
)
def test_camera_config_is_checked_at_construction(config, match):
    with pytest.raises(ValueError, match=match):
        gym.make(REACH, default_camera_config=config)


def test_camera_config_accepts_numpy_values():
    env = gym.make(
        REACH,
        default_camera_config={"distance": np.float32(0.8), "lookat": (0.1, 0.0, 0.2)},
    )
    cfg = env.unwrapped.default_camera_config
    assert cfg["distance"] == pytest.approx(0.8) and type(cfg["distance"]) is float
    assert isinstance(cfg["lookat"], np.ndarray) and cfg["lookat"].shape == (3,)


@pytest.mark.parametrize(
    ("environ", "match"),
    [
        ({"DISPLAY": None, "WAYLAND_DISPLAY": None, "MUJOCO_GL": None}, "no display"),
        ({"DISPLAY": None, "WAYLAND_DISPLAY": None, "MUJOCO_GL": "egl"}, "no display"),
        ({"DISPLAY": ":0", "MUJOCO_GL": "egl"}, "MUJOCO_GL=egl cannot open windows"),
        ({"DISPLAY": ":0", "MUJOCO_GL": "osmesa"}, "MUJOCO_GL=osmesa"),
    ],
)
def test_human_rendering_without_a_window_is_refused_at_construction(monkeypatch, environ, match):
    if not sys.platform.startswith("linux") and "no display" in match:
        pytest.skip("the DISPLAY check applies on Linux")
    for key, value in environ.items():
        if value is None:
            monkeypatch.delenv(key, raising=False)
        else:
            monkeypatch.setenv(key, value)
    with pytest.raises(ValueError, match=match) as exc:
        gym.make(REACH, render_mode="human")
    assert "rgb_array" in str(exc.value) and "MUJOCO_GL=egl" in str(exc.value)


def test_human_rendering_with_a_display_constructs_without_opening_a_window(monkeypatch):
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setenv("MUJOCO_GL", "glfw")
    env = gym.make(REACH, render_mode="human")  # the window opens at the first render only
    assert env.unwrapped._renderer is None
    env.unwrapped.render_mode = None  # never render: there is no real display here
    env.close()


def test_human_rendering_without_a_display_does_not_abort_the_interpreter():
    """The failure mode being fixed: GLFW's abort() (exit 134) in a headless process."""
    code = (
        "import os\n"
        "for k in ('DISPLAY', 'WAYLAND_DISPLAY'): os.environ.pop(k, None)\n"
        "import gymnasium as gym, rx150_env\n"
        "try:\n"
        "    env = gym.make('RX150Reach-v0', render_mode='human')\n"
        "    env.reset(seed=0)\n"
        "except ValueError as exc:\n"
        "    print('refused:', exc)\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env
    )
    assert res.returncode == 0, (res.returncode, res.stderr[-2000:])
    assert res.stdout.startswith("refused: render_mode='human' needs a window")
