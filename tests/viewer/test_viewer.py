"""The viewer without a browser: decimation, the page's bound, every source, the CLI."""

from __future__ import annotations

import base64
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rx150_env  # noqa: F401  (registers the ids)
from rx150_env.arm.kinematics import ARM_JOINT_NAMES
from rx150_env.errors import ConfigError, LoadError
from rx150_env.logs import JointLog, write_csv
from rx150_env.registration import scripted_policy
from rx150_env.rl.rollout import rollout
from rx150_env.sim.model import load_model
from rx150_env.viewer import MAX_PAGE_BYTES, Recording, view
from rx150_env.viewer.page import frame_indices, page_data, plot_indices
from rx150_env.viewer.recording import TWIN_RGBA, Plot, Series, Track, log_qpos, record_episode
from rx150_env.viewer.sources import open_recording

REPO = Path(__file__).resolve().parents[2]


def _f32(b64: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), dtype="<f4")


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=1, max_size=3000),
    st.integers(10, 500),
)
def test_plot_decimation_keeps_every_extreme_and_the_ends(values: list[float], most: int) -> None:
    v = np.array(values)
    idx = plot_indices(v, most)
    assert idx.size <= most and (np.diff(idx) > 0).all()
    assert idx[0] == 0 and idx[-1] == v.size - 1
    assert v[idx].max() == v.max() and v[idx].min() == v.min()
    if v.size <= most:
        assert idx.size == v.size  # a short run is plotted whole


@given(st.integers(1, 200_000), st.integers(2, 20_000))
def test_the_timeline_keeps_at_most_its_frames_and_the_last(n: int, most: int) -> None:
    idx = frame_indices(n, most)
    assert idx[0] == 0 and idx[-1] == n - 1 and idx.size <= most + 1
    assert (np.diff(idx) > 0).all()


def _ten_minute_replay() -> Recording:
    """What a 10-minute 100 Hz replay holds: two tracks, 11 joint lines, 5 errors, 1 distance."""
    t = np.arange(60_000) * 0.01
    q = np.column_stack([0.8 * np.sin(w * t) for w in (0.21, 0.37, 0.29, 0.41, 0.13)])
    model = load_model("scene")
    sim = q + 0.01 * np.sin(3 * t)[:, None]
    joints = [
        Series(f"{n} ({k})", np.degrees(a[:, j]))
        for k, a in (("log", q), ("twin", sim))
        for j, n in enumerate(ARM_JOINT_NAMES)
    ]
    err = [Series(n, np.degrees(sim - q)[:, j]) for j, n in enumerate(ARM_JOINT_NAMES)]
    spike = np.zeros(t.size)
    spike[31_415] = 7.0  # one sample: the decimated plot must still show it
    return Recording(
        title="ten minutes",
        kind="replay",
        model=model,
        time=t,
        tracks=[
            Track("log", log_qpos(q, None, model)),
            Track("twin", log_qpos(sim, None, model), TWIN_RGBA),
        ],
        plots=[
            Plot("joints", "deg", tuple(joints)),
            Plot("twin - log", "deg", tuple(err)),
            Plot("spike", "mm", (Series("spike", spike),)),
        ],
    )


def test_a_ten_minute_run_makes_a_page_under_the_bound_in_seconds() -> None:
    rec = _ten_minute_replay()
    start = time.perf_counter()
    page = view(rec)
    took = time.perf_counter() - start
    assert len(page) < MAX_PAGE_BYTES, f"{len(page) / 1e6:.2f} MB"
    assert took < 20.0, f"{took:.1f} s (about 1 s unloaded)"
    data = json.loads(re.search(r'id="rx150-data"[^>]*>(.*?)</script>', page.html, re.S)[1])
    assert data["samples"] == 60_000
    spike = data["plots"][2]["series"][0]
    assert _f32(spike["v"]).max() == 7.0
    assert _f32(spike["t"])[np.argmax(_f32(spike["v"]))] == pytest.approx(314.15, abs=1e-3)


def test_a_short_log_is_shown_whole() -> None:
    t = np.arange(300) * 0.01
    log = JointLog(t, np.column_stack([np.sin(t + k) for k in range(5)]), source="s")
    data = page_data(view(log).recording)
    assert _f32(data["time"]).size == 300
    series = data["plots"][0]["series"]
    for j, name in enumerate(ARM_JOINT_NAMES):
        assert series[j]["name"] == name
        np.testing.assert_allclose(_f32(series[j]["v"]), np.degrees(log.q[:, j]), rtol=1e-6)


def test_a_log_against_a_mission_is_scored_as_rx150_score_does(tmp_path: Path) -> None:
    from rx150_env.missions.mission import load_mission
    from rx150_env.missions.scoring import score_episode, window_log
    from rx150_env.viewer.recording import from_joint_log

    env_id = "RX150Waypoints-v0"
    env = gym.make(env_id)
    rec = record_episode(env, scripted_policy(env_id)(env), seed=0)
    env.close()
    log = JointLog(rec.time + 5.0, rec.tracks[0].qpos[:, :5], source="episode")
    mission = load_mission("seed")
    shown = from_joint_log(log, mission)
    t, q, _ = window_log(log.time, log.q, mission)
    score = score_episode(times=t, joints=q, mission=mission)
    assert shown.summary["DH rms error (mm)"] == 1e3 * score.rms_error_m
    assert shown.summary["waypoints reached"] == f"{score.waypoints_reached}/5"
    err = next(p for p in shown.plots if p.title.startswith("distance from")).series[0].values
    assert np.nanmax(err) == pytest.approx(1e3 * score.max_error_m, rel=1e-9)
    assert shown.mission is mission


def test_an_episode_keeps_the_reward_terms_of_every_step_and_the_score() -> None:
    env_id = "RX150Waypoints-v0"
    env = gym.make(env_id)
    rec = record_episode(env, scripted_policy(env_id)(env), seed=3)
    steps = list(rollout(env, scripted_policy(env_id)(env), 3))
    env.close()
    assert rec.time.size == len(steps)
    terms = {
        s.name: s.values for s in next(p for p in rec.plots if p.title == "reward terms").series
    }
    assert terms, "no reward term recorded"
    for name, values in terms.items():
        want = [np.nan] + [s.info[f"reward_{name}"] for s in steps[1:]]
        np.testing.assert_array_equal(values, want)
    reward = next(p for p in rec.plots if p.title == "reward").series[0].values
    np.testing.assert_array_equal(reward[1:], [s.reward for s in steps[1:]])
    assert rec.mission is not None and "DH rms error (mm)" in rec.summary
    tracking = next(p for p in rec.plots if p.title == "distance").series[0].values
    np.testing.assert_array_equal(tracking[1:], [1e3 * s.info["tracking_error"] for s in steps[1:]])
    assert rec.tracks[0].qpos.shape == (len(steps), env.unwrapped.model.nq)


def test_a_minari_episode_is_replayed_from_its_seed_to_its_stored_rewards(tmp_path: Path) -> None:
    from rx150_env.demos.minari_datasets import collect_dataset, load_collected
    from rx150_env.policies import PickPlaceExpert

    path = collect_dataset("RX150PickPlace-v0", PickPlaceExpert, 2, tmp_path, seed=7)
    rec = open_recording(path, episode=1)
    (ep,) = load_collected(path).iterate_episodes([1])
    assert rec.kind == "dataset" and rec.summary["seed"] == 8
    assert rec.summary["max |replayed - stored reward|"] == 0.0
    stored = next(s for p in rec.plots for s in p.series if s.name == "reward (stored)")
    np.testing.assert_array_equal(stored.values[1:], ep.rewards)
    # The cube (a free joint) moves with the replayed state.
    cube = rec.tracks[0].qpos[:, -7:-4]
    assert np.ptp(cube[:, 2]) > 0.02, "the cube never left the table"
    with pytest.raises(ConfigError, match="episode"):
        open_recording(path, episode=2)


def test_sources_that_do_not_fit_fail_in_one_line(tmp_path: Path) -> None:
    with pytest.raises(LoadError, match="neither a path that exists nor a registered id"):
        open_recording(tmp_path / "nothing.csv")
    with pytest.raises(ConfigError, match="apply to joint logs, not an env id"):
        open_recording("RX150Reach-v0", replay=True)
    with pytest.raises(ConfigError, match="view source must be"):
        view(42)


def _cli(*args: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "rx150_env.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=600,
        check=False,
    )


def test_rx150_view_writes_a_log_page_and_replay_view_the_twin(tmp_path: Path) -> None:
    import os

    t = np.arange(150) * 0.01
    write_csv(
        JointLog(t, np.column_stack([0.3 * np.sin(t + k) for k in range(5)])), tmp_path / "log"
    )
    env = {**os.environ, "PYTHONPATH": str(REPO), "DISPLAY": ""}
    proc = _cli("view", "log", "--out", "page.html", cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    assert "wrote page.html" in proc.stdout
    assert (tmp_path / "page.html").read_text().startswith("<!DOCTYPE html>")
    proc = _cli("replay", "log", "--view", "--out", "rep", cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    html = (tmp_path / "rep" / "replay.html").read_text()
    assert '"name":"twin"' in html
    # No source: still MuJoCo's interactive viewer, which needs a display.
    proc = _cli("view", cwd=tmp_path, env={**env, "WAYLAND_DISPLAY": ""})
    assert proc.returncode == 2 and "no display found" in proc.stderr


def test_rx150_evaluate_view_writes_the_first_held_out_episode(tmp_path: Path) -> None:
    import os

    env = {**os.environ, "PYTHONPATH": str(REPO), "DISPLAY": ""}
    run = REPO / "agents" / "pretrained" / "ppo_reach"
    proc = _cli(
        "evaluate",
        str(run),
        "--episodes",
        "2",
        "--seed",
        "5",
        "--out",
        "ev",
        "--view",
        "--json",
        cwd=tmp_path,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr
    assert str(Path("ev") / "view.html") in json.loads(proc.stdout)["files"]
    html = (tmp_path / "ev" / "view.html").read_text()
    assert "seed 5" in html and "RX150Reach-v0" in html


def test_a_notebook_shows_the_page_inline() -> None:
    t = np.arange(50) * 0.02
    page = view(JointLog(t, np.zeros((50, 5))))
    shown = page._repr_html_()
    assert shown.startswith("<iframe srcdoc=") and "&lt;!DOCTYPE html&gt;" in shown


def test_an_evaluation_episode_log_opens_as_it_was_scored() -> None:
    from rx150_env.rl.evaluation import run_episode

    env_id = "RX150Waypoints-v0"
    env = gym.make(env_id)
    episode = run_episode(env, scripted_policy(env_id)(env), seed=1)
    env.close()
    rec = view(episode).recording
    assert rec.kind == "episode" and rec.mission is episode.mission
    assert rec.summary["DH rms error (mm)"] == 1e3 * episode.score.rms_error_m
    np.testing.assert_array_equal(rec.tracks[0].qpos[:, :5], episode.joints)
