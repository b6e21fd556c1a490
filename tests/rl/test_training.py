"""PPO training from YAML configs: ``rl.training``, ``rx150 train`` and ``rx150 evaluate``.

Covers a short end-to-end run (every output file), reloading and evaluating it against the
scripted baseline, bit-exact reproducibility from the seed, the Waypoints and residual envs
through the training machinery (``score_*`` monitor columns), config validation before anything
is built (library and command line), the RL Baselines3 Zoo hyperparameter file against the
configs, and the committed pretrained runs under ``agents/pretrained/`` when there are any.

Kept fast for 2 shared cores: runs of one or two tiny rollouts, 1-3 evaluation episodes, and
subprocesses only where the command line itself is under test. The SB3 tests skip without the
``train`` extra.
"""

from __future__ import annotations

import ast
import csv
import importlib.util
import json
import math
import runpy
import shutil
import subprocess
import sys
import types
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml

import rx150_env  # noqa: F401  (registers the env ids)
from rx150_env.errors import ConfigError, LoadError
from rx150_env.registration import ENV_SPECS
from rx150_env.rl import ppo_envs, training
from rx150_env.rl.training import (
    EVAL_SEED_BASE,
    TEST_SEED_BASE,
    EpisodeScoreInfo,
    load_config,
    load_run,
    monitor_keywords,
    train,
    validate_config,
)

REPO = Path(__file__).resolve().parents[2]
CONFIGS = REPO / "configs"
ZOO_FILE = REPO / "agents" / "rl_zoo3_hyperparams.yml"
PRETRAINED = REPO / "agents" / "pretrained"
#: held-out episodes per pretrained run: two Reach ones (so the printed seed range spans two
#: seeds), one random Waypoints mission (each adds two long episodes, PPO and baseline)
PRETRAINED_EPISODES = {"RX150Reach-v0": 2}
#: training steps of the ``reach_run`` smoke run: two rollouts of 2 envs x SMOKE_STEPS / 4
SMOKE_STEPS = 1024
REACH = "RX150Reach-v0"
#: env id -> the config the zoo file has to mirror
ZOO_CONFIGS = {
    "RX150Reach-v0": "ppo_reach.yaml",
    "RX150Waypoints-v0": "ppo_waypoints.yaml",
    "RX150WaypointsResidual-v0": "ppo_waypoints_residual.yaml",
}
#: Registered ids without a PPO config, and so without an entry in the PPO zoo file:
#: pick-and-place is an off-policy + HER task (SAC/TQC), with no training config shipped yet.
NO_PPO_CONFIG = {"RX150PickPlace-v0"}

needs_sb3 = pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is None,
    reason="needs the train extra: pip install -e '.[train]'",
)


# --------------------------------------------------------------------------------------------
# helpers


def _tiny_config(name: str, seed: int = 0, **fields: Any) -> dict[str, Any]:
    """One rollout of 2 x 128 Reach steps, no evaluation, no checkpoints."""
    cfg = load_config(CONFIGS / "ppo_reach.yaml")
    cfg.update(
        name=name,
        seed=seed,
        n_envs=2,
        vec_env="dummy",
        total_timesteps=256,
        checkpoint_freq=0,
    )
    cfg["ppo"].update(n_steps=128, batch_size=128, n_epochs=2)
    cfg["eval"].update(freq=0, n_episodes=1, n_envs=1)
    cfg.update(fields)
    return cfg


def _read_monitor(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    """(columns, rows) of an SB3 Monitor CSV (a ``#{json}`` line, then a CSV table)."""
    lines = path.read_text().splitlines()
    assert lines[0].startswith("#{"), f"{path}: no Monitor header line"
    reader = csv.DictReader(lines[1:])
    rows = list(reader)
    return list(reader.fieldnames or []), rows


def _rx150(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """Run the installed ``rx150`` console script (or ``python -m rx150_env.cli``)."""
    script = Path(sys.executable).with_name("rx150")
    cmd = [str(script)] if script.is_file() else [sys.executable, "-m", "rx150_env.cli"]
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=timeout, cwd=REPO)


def _policy_params(run: Path) -> dict[str, np.ndarray]:
    from stable_baselines3 import PPO

    model = PPO.load(run / "model.zip", device="cpu")
    return {k: v.detach().cpu().numpy() for k, v in model.policy.state_dict().items()}


# --------------------------------------------------------------------------------------------
# a short end-to-end run


@pytest.fixture(scope="module")
def reach_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    """configs/ppo_reach.yaml cut down to 1024 steps on 2 subprocess envs: (run dir, config).

    Two rollouts of 2 x 256 steps, each followed by a checkpoint and a 2-episode evaluation:
    the least that exercises every output, the second evaluation included."""
    if importlib.util.find_spec("stable_baselines3") is None:
        pytest.skip("needs the train extra: pip install -e '.[train]'")
    cfg = load_config(CONFIGS / "ppo_reach.yaml")
    half = SMOKE_STEPS // 2
    cfg.update(name="smoke", total_timesteps=SMOKE_STEPS, n_envs=2, vec_env="subproc")
    cfg.update(checkpoint_freq=half)
    cfg["eval"].update(freq=half, n_episodes=2, n_envs=1)
    cfg["ppo"].update(n_steps=half // 2, batch_size=256, n_epochs=1)
    out = tmp_path_factory.mktemp("runs")
    run = train(cfg, out, progress_bar=False)
    assert run == out / "smoke"
    return run, validate_config(cfg)


@needs_sb3
def test_smoke_run_writes_model_vecnormalize_and_resolved_config(reach_run):
    run, cfg = reach_run
    for f in ("model.zip", "vecnormalize.npz", "config.yaml", "best/best_model.zip"):
        assert (run / f).is_file(), f
    assert not list(run.rglob("*.pkl")), "a run writes no pickles"
    # The resolved config: every default filled in, equal to what validation made of it.
    saved = yaml.safe_load((run / "config.yaml").read_text())
    run_id = saved.pop("run_id")
    assert isinstance(run_id, str) and len(run_id) == 32
    assert saved == cfg
    assert validate_config(saved) == saved
    assert set(saved["policy_kwargs"]) == set(training.DEFAULTS["policy_kwargs"])


@needs_sb3
def test_smoke_run_eval_json_and_evaluations_npz(reach_run):
    run, cfg = reach_run
    summary = json.loads((run / "eval.json").read_text())
    assert summary["env_id"] == REACH
    assert summary["seed"] == cfg["seed"]
    assert summary["eval_seed_base"] == EVAL_SEED_BASE
    assert summary["total_timesteps"] >= SMOKE_STEPS
    assert summary["fps"] > 0 and summary["wall_time_s"] >= 0
    curve = summary["curve"]
    assert curve["timesteps"] == [SMOKE_STEPS // 2, SMOKE_STEPS]
    assert len(curve["mean_reward"]) == 2 and all(math.isfinite(r) for r in curve["mean_reward"])
    assert len(curve["success_rate"]) == 2 and all(0 <= s <= 1 for s in curve["success_rate"])

    data = np.load(run / "evaluations.npz")
    assert data["timesteps"].tolist() == [SMOKE_STEPS // 2, SMOKE_STEPS]
    assert data["results"].shape == (2, 2)  # 2 evaluations x 2 episodes
    assert data["ep_lengths"].tolist() == [[100, 100], [100, 100]]
    np.testing.assert_allclose(data["results"].mean(axis=1), curve["mean_reward"], rtol=1e-6)


@needs_sb3
def test_smoke_run_monitor_csvs_have_the_info_keywords(reach_run):
    run, cfg = reach_run
    files = sorted((run / "monitor").glob("*.monitor.csv"))
    assert [f.name for f in files] == ["env0.monitor.csv", "env1.monitor.csv"]
    for f in files:
        columns, rows = _read_monitor(f)
        assert columns == ["r", "l", "t", *monitor_keywords(REACH)]
        assert "is_success" in columns
        # 1024 steps on 2 envs = 512 steps each = 5 whole 100-step episodes.
        assert len(rows) == SMOKE_STEPS // 2 // 100
        assert {row["l"] for row in rows} == {"100"}
        assert {row["is_success"] for row in rows} <= {"True", "False"}
        assert all(0 <= float(row["distance"]) < 1 for row in rows)


@needs_sb3
def test_smoke_run_checkpoints_and_tensorboard(reach_run):
    run, _ = reach_run
    ckpt = run / "checkpoints"
    for steps in (SMOKE_STEPS // 2, SMOKE_STEPS):
        assert (ckpt / f"model_{steps}_steps.zip").is_file()
        assert (ckpt / f"model_vecnormalize_{steps}_steps.npz").is_file()
    events = sorted((run / "tb").rglob("events.out.tfevents.*"))
    assert events, "no TensorBoard event files under tb/"
    ea_mod = pytest.importorskip("tensorboard.backend.event_processing.event_accumulator")
    acc = ea_mod.EventAccumulator(str(events[0].parent))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    for tag in ("rollout/ep_rew_mean", "train/loss", "eval/mean_reward", "time/fps"):
        assert tag in tags, f"{tag} not logged; got {sorted(tags)}"


@needs_sb3
def test_reload_and_evaluate_against_the_baseline(reach_run, tmp_path):
    from stable_baselines3.common.evaluation import evaluate_policy

    from rx150_env.rl.comparison import evaluate_run

    run, cfg = reach_run
    model, venv, loaded = load_run(run, n_envs=1)
    assert loaded["env_id"] == REACH
    assert venv.training is False and venv.norm_reward is False
    assert venv.obs_rms.count > SMOKE_STEPS  # the saved statistics, not fresh ones
    rewards, lengths = evaluate_policy(
        model, venv, n_eval_episodes=2, deterministic=True, return_episode_rewards=True
    )
    assert lengths == [100, 100] and all(math.isfinite(r) for r in rewards)
    venv.close()

    result = evaluate_run(run, episodes=3, out=tmp_path, progress=False)
    on_disk = json.loads((tmp_path / "evaluate.json").read_text())
    assert on_disk == json.loads(json.dumps(result))
    assert on_disk["env_id"] == REACH
    assert on_disk["episodes"] == 3 and on_disk["first_seed"] == TEST_SEED_BASE
    assert set(on_disk["results"]) == {"ppo", "baseline"}
    for name in ("ppo", "baseline"):
        row = on_disk["results"][name]
        assert row["episodes"] == 3
        assert 0 <= row["success_rate"] <= 1
        assert 0 <= row["within_10mm_rate"] <= 1
        assert row["mean_final_distance_m"] >= 0
    assert not (run / "evaluate.json").exists()  # --out was honoured


@needs_sb3
def test_load_run_env_plays_the_held_out_episodes(reach_run):
    run, cfg = reach_run
    _, venv, _ = load_run(run, n_envs=1)
    obs = venv.reset()
    raw, _ = gym.make(REACH, **cfg["env_kwargs"]).reset(seed=TEST_SEED_BASE)
    venv.close()
    np.testing.assert_array_equal(obs[0], venv.normalize_obs(raw))


# --------------------------------------------------------------------------------------------
# reproducibility


@needs_sb3
def test_same_seed_gives_the_same_first_rollout_and_update(tmp_path):
    runs = {
        key: train(_tiny_config(key, seed), tmp_path, progress_bar=False)
        for key, seed in (("a", 0), ("b", 0), ("c", 1))
    }

    def episodes(run: Path) -> list[list[tuple[str, ...]]]:
        out = []
        for f in sorted((run / "monitor").glob("*.monitor.csv")):
            _, rows = _read_monitor(f)
            out.append([(r["r"], r["l"], r["is_success"], r["distance"]) for r in rows])
        return out

    # Same seed: the same episodes (rewards to the printed digit), statistics and weights.
    assert episodes(runs["a"]) == episodes(runs["b"])
    assert all(len(env_eps) == 1 for env_eps in episodes(runs["a"]))  # 128 steps: 1 episode
    pa, pb = _policy_params(runs["a"]), _policy_params(runs["b"])
    assert pa.keys() == pb.keys()
    for key in pa:
        np.testing.assert_array_equal(pa[key], pb[key], err_msg=key)
    na, nb = (np.load(runs[k] / "vecnormalize.npz") for k in "ab")
    for key in ("obs/mean", "obs/var", "obs/count", "ret/var"):
        np.testing.assert_array_equal(na[key], nb[key], err_msg=key)

    # Another seed: other episodes and other weights (so the comparison above means something).
    assert episodes(runs["a"]) != episodes(runs["c"])
    pc = _policy_params(runs["c"])
    assert any(not np.array_equal(pa[k], pc[k]) for k in pa)


class _RecordResetSeeds(gym.Wrapper):
    """Appends ``(label, seed)`` to ``log`` on every reset."""

    def __init__(self, env: gym.Env, label: str | None, log: list) -> None:
        super().__init__(env)
        self._label, self._log = label, log

    def reset(self, **kwargs: Any):
        self._log.append((self._label, kwargs.get("seed")))
        return self.env.reset(**kwargs)


@needs_sb3
def test_training_envs_get_the_documented_seeds(tmp_path, monkeypatch):
    seen: list[tuple[str | None, int | None]] = []
    real_make_env_fn = training.make_env_fn

    def recording_make_env_fn(env_id, env_kwargs, monitor_file=None, append=False):
        make = real_make_env_fn(env_id, env_kwargs, monitor_file, append)
        return lambda: _RecordResetSeeds(make(), monitor_file, seen)

    monkeypatch.setattr(ppo_envs, "make_env_fn", recording_make_env_fn)
    train(_tiny_config("seeded", seed=1), tmp_path, progress_bar=False)
    first: dict[str, int | None] = {}
    for label, seed in seen:
        if label is not None:  # training envs (the eval env has no monitor file)
            first.setdefault(Path(label).name, seed)
    assert first == {"env0": 1000, "env1": 1001}


# --------------------------------------------------------------------------------------------
# the Waypoints envs through the training machinery


@needs_sb3
@pytest.mark.parametrize(
    "env_id, env_kwargs",
    [
        ("RX150Waypoints-v0", {"mission": "random"}),
        ("RX150WaypointsResidual-v0", {"mission": "random", "residual_scale": 0.01}),
    ],
    ids=["waypoints", "residual"],
)
def test_waypoints_smoke_run_logs_the_episode_score(tmp_path, env_id, env_kwargs):
    cfg = load_config(CONFIGS / ZOO_CONFIGS[env_id])
    cfg.update(name="wp", env_kwargs=env_kwargs, n_envs=1, total_timesteps=1024, checkpoint_freq=0)
    cfg["ppo"].update(n_steps=1024, batch_size=256, n_epochs=1)
    cfg["eval"].update(freq=1024, n_episodes=1, n_envs=1)
    run = train(cfg, tmp_path, progress_bar=False)

    columns, rows = _read_monitor(run / "monitor" / "env0.monitor.csv")
    score_cols = [f"score_{k}" for k in EpisodeScoreInfo.FIELDS]
    assert columns == ["r", "l", "t", "is_success", *score_cols]
    assert rows, "no episode finished within 1024 steps"
    for row in rows:
        values = {c: float(row[c]) for c in score_cols}
        # The env's own score; an untrained policy does not track, so it has no lag (NaN).
        assert all(math.isfinite(v) for k, v in values.items() if k != "score_lag_s"), row
        assert values["score_rms_error_m"] >= 0
        assert values["score_max_error_m"] >= values["score_rms_error_m"]
        assert values["score_waypoints_reached"] == int(values["score_waypoints_reached"]) >= 0
    summary = json.loads((run / "eval.json").read_text())
    assert summary["env_id"] == env_id and summary["curve"]["timesteps"] == [1024]
    assert all(0 <= s <= 1 for s in summary["curve"]["success_rate"])


# --------------------------------------------------------------------------------------------
# config validation, before anything is built

#: (id, YAML text, words the error must contain)
BAD_CONFIGS = [
    ("unknown-key", "name: x\nbogus: 1\n", ["'bogus'", "unknown key"]),
    ("unknown-nested-key", "ppo:\n  foo: 1\n", ["'ppo.foo'", "unknown key"]),
    ("negative-timesteps", "total_timesteps: -5\n", ["'total_timesteps'", "-5"]),
    ("float-timesteps", "total_timesteps: 1.0e+6\n", ["'total_timesteps'", "integer"]),
    ("unknown-env-id", "env_id: Nope-v0\n", ["'env_id'", "Nope-v0", "RX150Reach-v0"]),
    (
        "batch-larger-than-rollout",
        "n_envs: 2\nppo: {n_steps: 128, batch_size: 512}\n",
        ["'ppo.batch_size'", "256"],
    ),
    ("bad-vec-env", "vec_env: threads\n", ["'vec_env'", "threads"]),
    ("bad-env-kwargs", "env_kwargs: {reward_type: bogus}\n", ["env_kwargs", "reward_type"]),
    ("unknown-env-kwarg", "env_kwargs: {nope: 1}\n", ["env_kwargs", "nope"]),
    ("env-kwargs-not-mapping", "env_kwargs: [1]\n", ["'env_kwargs'", "mapping"]),
    ("section-not-mapping", "eval: 5\n", ["'eval'", "mapping"]),
    ("bad-activation", "policy_kwargs: {activation_fn: swish}\n", ["activation_fn", "tanh"]),
    ("list", "- 1\n- 2\n", ["mapping"]),
    ("scalar", "just a string\n", ["mapping"]),
    ("invalid-yaml", "ppo: {n_steps: [1, 2\n", ["not valid YAML"]),
]
BAD_PARAMS = [pytest.param(text, words, id=name) for name, text, words in BAD_CONFIGS]


@pytest.mark.parametrize("text, words", BAD_PARAMS)
def test_load_config_rejects_a_bad_config_naming_the_field(tmp_path, text, words):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        load_config(path)
    for word in words:
        assert word in str(info.value), f"{word!r} not in {str(info.value)!r}"


@pytest.mark.parametrize("text", ["[]\n", "false\n", "0\n"], ids=["empty-list", "false", "zero"])
def test_load_config_rejects_a_falsy_non_mapping(tmp_path, text):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match="mapping"):
        load_config(path)


def test_load_config_empty_file_means_all_defaults(tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_text("# nothing but a comment\n")
    assert load_config(path) == validate_config({})
    assert load_config(path)["total_timesteps"] == training.DEFAULTS["total_timesteps"]


def test_load_config_missing_file(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        load_config(tmp_path / "nope.yaml")


@pytest.mark.parametrize("name", sorted(p.name for p in CONFIGS.glob("ppo_*.yaml")))
def test_shipped_configs_validate(name):
    cfg = load_config(CONFIGS / name)
    assert cfg["env_id"] in ENV_SPECS
    assert cfg["name"] == Path(name).stem


@pytest.mark.parametrize("text, words", BAD_PARAMS)
def test_rx150_train_rejects_a_bad_config_before_training(tmp_path, capsys, text, words):
    """In-process ``main`` (an escaping exception would fail the test, so no traceback check
    is needed); the console script itself is run by the bad-override test below."""
    from rx150_env.cli.app import main

    path = tmp_path / "bad.yaml"
    path.write_text(text)
    out = tmp_path / "runs"
    assert main(["train", "--config", str(path), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rx150 train: "), err
    for word in words:
        assert word in err, f"{word!r} not in {err!r}"
    assert not out.exists(), "a run directory was created for a bad config"


def test_rx150_train_rejects_a_bad_override(tmp_path):
    """The ``rx150`` console script in a subprocess: exit code 2 and no traceback."""
    out = tmp_path / "runs"
    res = _rx150(
        "train",
        "--config",
        str(CONFIGS / "ppo_reach.yaml"),
        "--out",
        str(out),
        "--timesteps",
        "-5",
    )
    assert res.returncode == 2
    assert "'total_timesteps'" in res.stderr and "Traceback" not in res.stderr
    assert not out.exists()


# --------------------------------------------------------------------------------------------
# rx150 evaluate


@needs_sb3  # rx150 evaluate imports SB3 before it looks at the directory
def test_rx150_evaluate_on_a_non_run_directory_is_a_clean_error(tmp_path):
    res = _rx150("evaluate", str(tmp_path), "--episodes", "1")
    assert res.returncode == 2, res.stderr
    assert res.stderr == f"rx150 evaluate: {tmp_path} is not a training run: model.zip is missing\n"
    assert not (tmp_path / "evaluate.json").exists()


@needs_sb3
@pytest.mark.parametrize("what", ["missing-dir", "no-config"])
def test_evaluate_names_what_is_missing(tmp_path, capsys, what):
    from rx150_env.cli.app import main

    target = tmp_path / "not_a_run"
    if what == "no-config":
        target.mkdir()
        (target / "model.zip").write_bytes(b"")
    assert main(["evaluate", str(target), "--episodes", "1"]) == 2
    missing = "config.yaml" if what == "no-config" else "model.zip"
    assert capsys.readouterr().err == (
        f"rx150 evaluate: {target} is not a training run: {missing} is missing\n"
    )


@needs_sb3
def test_agents_evaluate_script_is_rx150_evaluate(tmp_path, capsys, monkeypatch):
    script = REPO / "agents" / "evaluate.py"
    help_ = subprocess.run(
        [sys.executable, str(script), "--help"], capture_output=True, text=True, timeout=120
    )
    assert help_.returncode == 0 and help_.stdout.startswith("usage: rx150 evaluate")
    monkeypatch.setattr(sys, "argv", [str(script), str(tmp_path)])
    with pytest.raises(SystemExit) as exit_:
        runpy.run_path(str(script), run_name="__main__")
    assert exit_.value.code == 2
    assert capsys.readouterr().err.startswith(f"rx150 evaluate: {tmp_path} is not a training run")


def _pretrained_runs() -> list[Any]:
    runs = (
        sorted(
            p
            for p in PRETRAINED.iterdir()
            if p.is_dir()
            and not p.name.startswith((".", "_"))
            and not (p / "model.safetensors").is_file()  # a LeRobot policy: test_lerobot_policy
        )
        if PRETRAINED.is_dir()
        else []
    )
    if runs:
        return [pytest.param(p, id=p.name) for p in runs]
    return [
        pytest.param(
            None,
            id="none",
            marks=pytest.mark.skip(reason="no agents/pretrained/<name>/ runs committed yet"),
        )
    ]


@needs_sb3
@pytest.mark.parametrize("run_dir", _pretrained_runs())
def test_pretrained_run_evaluates_and_prints_the_table(run_dir, tmp_path, capsys):
    """``rx150 evaluate`` in-process (its console script is run by the non-run-directory test)."""
    from rx150_env.cli.app import main
    from rx150_env.rl.offpolicy import ACTOR_FILE, is_actor_run, load_offpolicy_config
    from rx150_env.rl.residual import BASE_FILE, RESIDUAL_FILE, load_residual_config

    # A PPO run (SB3 zip + normalisation statistics), an off-policy actor (a NumPy archive) or
    # a residual on a frozen actor (two NumPy archives).
    actor = is_actor_run(run_dir)
    residual = (run_dir / RESIDUAL_FILE).is_file()
    files = (
        (RESIDUAL_FILE, BASE_FILE, "config.yaml")
        if residual
        else (ACTOR_FILE, "config.yaml")
        if actor
        else ("model.zip", "vecnormalize.npz", "config.yaml")
    )
    for f in files:
        assert (run_dir / f).is_file(), f"{run_dir} lacks {f}"
    assert not list(run_dir.rglob("*.pkl")), f"{run_dir} still holds pickles"
    if residual:
        cfg = load_residual_config(run_dir / "config.yaml")
    elif actor:
        cfg = load_offpolicy_config(run_dir / "config.yaml")
    else:
        cfg, _ = training.read_run_config(run_dir)
    n = PRETRAINED_EPISODES.get(cfg["env_id"], 1)
    assert main(["evaluate", str(run_dir), "--episodes", str(n), "--out", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    last = TEST_SEED_BASE + n - 1
    assert lines[0] == f"{cfg['env_id']}: held-out seeds {TEST_SEED_BASE}..{last}"
    names = (
        ["ppo/random", "baseline/random", "ppo/seed", "baseline/seed"]
        if training.is_waypoints(cfg["env_id"])
        else ["ppo", "baseline"]
    )
    assert [line.split()[0] for line in lines[2:]] == names
    result = json.loads((tmp_path / "evaluate.json").read_text())
    assert set(result["results"]) == set(names)
    for row in result["results"].values():
        assert 0 <= row["success_rate"] <= 1


# --------------------------------------------------------------------------------------------
# agents/rl_zoo3_hyperparams.yml against the configs

_PPO_LR = ("learning_rate", "lr_schedule")
#: zoo key -> the config field it stands for
ZOO_KEYS = {
    "env_kwargs": "env_kwargs",
    "n_envs": "n_envs",
    "n_timesteps": "total_timesteps",
    "policy": "(MlpPolicy/MultiInputPolicy, as train() picks it from the observation space)",
    "normalize": "normalize",
    "learning_rate": "ppo.learning_rate + ppo.lr_schedule",
    **{k: f"ppo.{k}" for k in training.DEFAULTS["ppo"] if k not in _PPO_LR},
    "policy_kwargs": "policy_kwargs",
    "monitor_kwargs": "(Monitor info_keywords: monitor_keywords(env_id))",
}
#: what the zoo's eval() of the policy_kwargs string sees as ``nn``
_NN = types.SimpleNamespace(Tanh="tanh", ReLU="relu", ELU="elu", LeakyReLU="leaky_relu")


def _zoo_entries() -> dict[str, dict[str, Any]]:
    return yaml.safe_load(ZOO_FILE.read_text())


def _zoo_eval(text: str) -> Any:
    """The zoo evaluates these strings as Python; here with only ``dict`` and ``nn`` in scope."""
    return eval(text, {"__builtins__": {}}, {"dict": dict, "nn": _NN})


def _zoo_to_config(entry: dict[str, Any]) -> dict[str, Any]:
    """The part of our config schema that a zoo entry determines."""
    norm = entry["normalize"]
    norm = ast.literal_eval(norm) if isinstance(norm, str) else {} if norm is True else None
    assert isinstance(norm, dict), f"normalize must be true or a dict string; got {norm!r}"
    lr = entry["learning_rate"]
    if isinstance(lr, str):
        schedule, value = lr.split("_")
        assert schedule == "lin", lr
        lr, lr_schedule = float(value), "linear"
    else:
        lr, lr_schedule = float(lr), "constant"
    ppo = {"learning_rate": lr, "lr_schedule": lr_schedule, "target_kl": None}
    ppo.update({k: entry[k] for k in training.DEFAULTS["ppo"] if k in entry and k not in _PPO_LR})
    pk = _zoo_eval(entry["policy_kwargs"])
    arch = pk.pop("net_arch")
    assert isinstance(arch, dict) and arch["pi"] == arch["vf"], arch
    return {
        "env_kwargs": entry.get("env_kwargs", {}),
        "n_envs": entry["n_envs"],
        "total_timesteps": int(float(entry["n_timesteps"])),
        "normalize": {
            "obs": norm.get("norm_obs", True),
            "reward": norm.get("norm_reward", True),
            "clip_obs": norm.get("clip_obs", 10.0),
        },
        "ppo": ppo,
        "policy_kwargs": {"net_arch": arch["pi"], **pk},
    }


def test_zoo_file_covers_every_registered_id():
    entries = _zoo_entries()
    assert set(entries) == set(ENV_SPECS) - NO_PPO_CONFIG == set(ZOO_CONFIGS)
    assert "python -m rl_zoo3.train --algo ppo --env RX150Reach-v0" in ZOO_FILE.read_text()
    assert "--gym-packages rx150_env" in ZOO_FILE.read_text()


@pytest.mark.parametrize("env_id", sorted(ZOO_CONFIGS))
def test_zoo_entry_mirrors_its_config(env_id):
    entry = _zoo_entries()[env_id]
    unknown = set(entry) - set(ZOO_KEYS)
    assert not unknown, f"{env_id}: keys without a config field: {sorted(unknown)}"
    cfg = load_config(CONFIGS / ZOO_CONFIGS[env_id])
    assert cfg["env_id"] == env_id
    assert entry["n_timesteps"] == cfg["total_timesteps"]
    zoo = _zoo_to_config(entry)
    assert zoo == {k: cfg[k] for k in zoo}
    obs_space = gym.make(env_id, **cfg["env_kwargs"]).observation_space
    assert entry["policy"] == (
        "MultiInputPolicy" if isinstance(obs_space, gym.spaces.Dict) else "MlpPolicy"
    )
    keywords = _zoo_eval(entry["monitor_kwargs"])["info_keywords"]
    assert isinstance(keywords, tuple) and "is_success" in keywords
    assert set(keywords) <= set(monitor_keywords(env_id))


@needs_sb3
@pytest.mark.parametrize("env_id", sorted(ZOO_CONFIGS))
def test_zoo_monitor_keywords_are_in_the_raw_envs_final_info(env_id):
    """The zoo's Monitor wraps the env directly (no EpisodeScoreInfo): every info keyword has to
    be in the env's own final-step info, or Monitor raises KeyError at the first episode end."""
    from stable_baselines3.common.monitor import Monitor

    entry = _zoo_entries()[env_id]
    keywords = _zoo_eval(entry["monitor_kwargs"])["info_keywords"]
    env = Monitor(gym.make(env_id, **entry["env_kwargs"]), info_keywords=keywords)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    done = False
    while not done:
        _, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    assert set(keywords) <= set(info["episode"]) | set(info)
    assert len(env.get_episode_rewards()) == 1
    env.close()


# --------------------------------------------------------------------------------------------
# every numeric config field through check_number


def _numeric_fields(d: dict[str, Any] = training.DEFAULTS, prefix: str = ""):
    """(dotted field, default) for every number of DEFAULTS (target_kl: its valid 0.01)."""
    for key, value in d.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and key != "env_kwargs":
            yield from _numeric_fields(value, f"{name}.")
        elif name == "ppo.target_kl":
            yield name, 0.01 if value is None else value
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            yield name, value
        elif name == "policy_kwargs.net_arch":
            yield f"{name}[0]", value[0]


NUMERIC_FIELDS = dict(_numeric_fields())


def _config_with(field: str, value: Any) -> dict[str, Any]:
    cfg: dict[str, Any] = {}
    *sections, last = field.split(".")
    node = cfg
    for section in sections:
        node = node.setdefault(section, {})
    if last.endswith("[0]"):
        node[last[:-3]] = [value, 256]
    else:
        node[last] = value
    return cfg


def test_the_numeric_fields_are_all_found():
    assert len(NUMERIC_FIELDS) == 22  # a new numeric field is found (and tested) here
    assert {"n_envs", "ppo.learning_rate", "ppo.target_kl", "eval.freq"} <= set(NUMERIC_FIELDS)


BAD_NUMBERS = {
    "bool": True,
    "inf": float("inf"),
    "nan": float("nan"),
    "huge": 1e300,
    "string": "3e-4",
    "list": [1],
    "numpy-bool": np.bool_(True),
}


@pytest.mark.parametrize("bad", list(BAD_NUMBERS))
@pytest.mark.parametrize("field", list(NUMERIC_FIELDS))
def test_every_numeric_field_refuses_a_non_number(field, bad):
    with pytest.raises(ConfigError) as exc:
        validate_config(_config_with(field, BAD_NUMBERS[bad]))
    assert f"'{field}'" in str(exc.value), str(exc.value)


@pytest.mark.parametrize("field", [f for f, v in NUMERIC_FIELDS.items() if isinstance(v, int)])
def test_every_integer_field_refuses_a_float(field):
    with pytest.raises(ConfigError, match="integer"):
        validate_config(_config_with(field, float(NUMERIC_FIELDS[field])))


def test_numpy_scalars_are_accepted_and_become_python_numbers():
    cfg: dict[str, Any] = {}
    for field, value in NUMERIC_FIELDS.items():
        as_numpy = np.int64(value) if isinstance(value, int) else np.float64(value)
        for key, v in _config_with(field, as_numpy).items():
            if isinstance(v, dict):
                cfg.setdefault(key, {}).update(v)
            else:
                cfg[key] = v
    cfg["ppo"]["batch_size"] = np.int64(512)
    resolved = validate_config(cfg)
    yaml.safe_dump(resolved)  # plain Python types only, or safe_dump refuses
    flat = dict(_numeric_fields(resolved))
    for field, value in flat.items():
        assert type(value) in (int, float), (field, type(value))


def test_a_huge_rollout_is_refused_before_sb3_allocates_it():
    with pytest.raises(ConfigError, match="MAX_ROLLOUT_STEPS"):
        validate_config({"n_envs": 256, "ppo": {"n_steps": 1_000_000}})


# --------------------------------------------------------------------------------------------
# rx150 evaluate never overwrites results


@pytest.fixture
def no_episodes(monkeypatch):
    """Makes running any episode an error: the checks must come first."""
    from rx150_env.rl import comparison

    def refuse(*args, **kwargs):
        raise AssertionError("an episode ran before the output was checked")

    monkeypatch.setattr(comparison, "run_episode", refuse)


@needs_sb3
def test_evaluate_writes_outside_the_run_folder_by_default(tmp_path, monkeypatch):
    from rx150_env.rl.comparison import default_out, evaluate_run

    run = PRETRAINED / "ppo_reach"
    committed = (run / "evaluate.json").read_bytes()
    monkeypatch.chdir(tmp_path)
    assert default_out(run) == Path("runs/evaluate/ppo_reach")
    result = evaluate_run(run, episodes=1, progress=False)
    written = json.loads((tmp_path / "runs/evaluate/ppo_reach/evaluate.json").read_text())
    assert written == json.loads(json.dumps(result)) and written["episodes"] == 1
    assert (run / "evaluate.json").read_bytes() == committed


@needs_sb3
def test_evaluate_refuses_to_replace_results_of_other_settings(tmp_path, no_episodes):
    from rx150_env.rl.comparison import evaluate_run

    run = PRETRAINED / "ppo_reach"
    shutil.copy(run / "evaluate.json", tmp_path / "evaluate.json")  # 512 episodes
    with pytest.raises(ConfigError, match="exists with other settings.*--overwrite"):
        evaluate_run(run, episodes=64, out=tmp_path, progress=False)
    assert (tmp_path / "evaluate.json").read_bytes() == (run / "evaluate.json").read_bytes()


@needs_sb3
def test_evaluate_checks_out_before_any_episode(tmp_path, no_episodes, capsys):
    from rx150_env.cli.app import main

    target = tmp_path / "a_file"
    target.write_text("x")
    args = ["evaluate", str(PRETRAINED / "ppo_reach"), "--episodes", "1", "--out", str(target)]
    assert main(args) == 2
    assert (
        capsys.readouterr().err
        == f"rx150 evaluate: --out {str(target)!r} is a file, not a folder\n"
    )


# --------------------------------------------------------------------------------------------
# fine-tuning: train --init-from


def test_init_from_starts_at_the_runs_weights_and_statistics(tmp_path: Path) -> None:
    from rx150_env.rl.runs import FINETUNE_FILE

    first = training.train(_tiny_config("first"), tmp_path, progress_bar=False)
    # A vanishing learning rate: the fine-tuned weights stay the initial run's, while a run
    # from scratch with the same seed starts (and stays) elsewhere.
    still = _tiny_config("still", seed=1)
    still["ppo"].update(learning_rate=1e-12, lr_schedule="constant")
    tuned = training.train(still, tmp_path, progress_bar=False, init_from=first)
    scratch = training.train({**still, "name": "scratch"}, tmp_path, progress_bar=False)
    a, b, c = (_policy_params(r) for r in (first, tuned, scratch))
    assert all(np.allclose(a[k], b[k], atol=1e-6) for k in a)
    assert not all(np.allclose(a[k], c[k], atol=1e-3) for k in a)
    assert json.loads((tuned / FINETUNE_FILE).read_text()) == {"init_from": str(first)}
    stats = np.load(first / "vecnormalize.npz")
    tuned_stats = np.load(tuned / "vecnormalize.npz")
    # the observation statistics carried on (one more rollout of counts on top of the first)
    assert tuned_stats["obs/count"] > stats["obs/count"]


def test_init_from_a_folder_that_is_not_a_run_is_refused(tmp_path: Path) -> None:
    with pytest.raises(LoadError, match="init-from .* is not a training run: model.zip"):
        training.train(_tiny_config("x"), tmp_path, progress_bar=False, init_from=tmp_path)


def test_agents_import_nothing_private() -> None:
    for script in sorted((REPO / "agents").glob("*.py")):
        for node in ast.walk(ast.parse(script.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("rx150_env"):
                private = [a.name for a in node.names if a.name.startswith("_")]
                assert not private, f"{script.name} imports {private} from {node.module}"


def test_a_run_embeds_the_files_its_env_kwargs_name(tmp_path, monkeypatch):
    """randomize: FILE and model_params: FILE, relative to where training ran: the run's
    config.yaml holds their content, so it loads from any folder and later edits of the
    files change nothing."""
    from rx150_env.sim.params import ModelParams, save_params

    recipe_dir = tmp_path / "recipes"
    recipe_dir.mkdir()
    (recipe_dir / "recipe.yaml").write_text("servo_stiffness: [0.8, 1.2]\n")
    params = ModelParams.nominal().replace(delay=0.01)
    save_params(recipe_dir / "params.yaml", params)
    monkeypatch.chdir(recipe_dir)
    kwargs = {"randomize": "recipe.yaml", "model_params": "params.yaml"}
    run = train(_tiny_config("embedded", env_kwargs=kwargs), tmp_path / "runs", progress_bar=False)
    # Elsewhere, with the files edited and then gone.
    (recipe_dir / "recipe.yaml").write_text("servo_stiffness: [0.1, 10.0]\n")
    (recipe_dir / "params.yaml").unlink()
    monkeypatch.chdir(tmp_path)
    model, venv, cfg = load_run(run)
    assert cfg["env_kwargs"]["randomize"] == {"servo_stiffness": [0.8, 1.2]}
    assert cfg["env_kwargs"]["model_params"] == params.to_dict()
    robot = venv.venv.envs[0].unwrapped.robot if hasattr(venv, "venv") else None
    robot = robot or venv.envs[0].unwrapped.robot
    assert robot.model_params == params
    assert tuple(robot.recipe.servo_stiffness) == (0.8, 1.2)
    venv.close()
