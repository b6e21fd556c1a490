"""The page in a real browser (headless Chromium): the arm is drawn, the timeline moves it to the
logged joints, the plots hold the logged values; for a log and for a replay beside its twin.

Skipped only where chromium is absent (``scripts/setup.sh`` installs it, so CI runs these).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from browser import page_state, screenshot

from rx150_env.arm.kinematics import ARM_JOINT_NAMES
from rx150_env.logs import JointLog
from rx150_env.sim.model import load_model
from rx150_env.viewer import view
from rx150_env.viewer.recording import Plot, Series, from_joint_log, log_qpos
from rx150_env.viewer.scene import body_positions

INJECTED = '<b id="injected">x</b>'


def _log() -> JointLog:
    t = np.arange(200) * 0.01
    q = np.column_stack(
        [0.9 * np.sin(1.5 * t), 0.4 * np.sin(t), -0.5 * np.sin(1.2 * t), 0.6 * t, 0.3 * t]
    )
    fingers = np.column_stack([0.02 - 0.005 * t, -(0.02 - 0.005 * t)])
    return JointLog(t, q, fingers=fingers, source="synthetic")


@pytest.fixture(scope="module")
def log_page(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, JointLog]:
    log = _log()
    path = tmp_path_factory.mktemp("viewer") / "log.html"
    rec = from_joint_log(log)
    # A name from a file (a mission's, a dataset's) is shown as text, never run as markup.
    rec.plots.append(Plot("names", "", (Series(INJECTED, np.zeros(len(log))),)))
    view(rec).save(path)
    return path, log


@pytest.mark.parametrize("row", [37, 151])
def test_the_timeline_moves_the_arm_to_the_logged_joints(
    log_page: tuple[Path, JointLog], row: int, tmp_path: Path
) -> None:
    path, log = log_page
    t = float(log.time[row])
    state, _ = page_state(path, f"t={t}", tmp_path)
    assert state["webgl"], "the page drew no 3D view (WebGL unavailable)"
    assert state["frame"] == row and state["frameTime"] == pytest.approx(t, abs=1e-6)
    (track,) = state["tracks"]
    model = load_model("scene")
    qpos = log_qpos(log.q, log.fingers, model)[row]
    np.testing.assert_allclose(track["qpos"], qpos, atol=1e-6)  # float32 in the page
    # The drawn bodies sit where MuJoCo's own kinematics puts them for the logged joints.
    xpos = body_positions(model, qpos)
    for b in range(model.nbody):
        np.testing.assert_allclose(track["bodies"][model.body(b).name], xpos[b], atol=2e-6)


def test_the_plots_hold_the_logged_values(log_page: tuple[Path, JointLog], tmp_path: Path) -> None:
    path, log = log_page
    row = 120
    state, dom = page_state(path, f"t={log.time[row]}", tmp_path)
    joints = state["plots"][0]["values"]
    for j, name in enumerate(ARM_JOINT_NAMES):
        assert joints[name] == pytest.approx(np.degrees(log.q[row, j]), abs=1e-4)
        # ... and the readout under the plot says so.
        assert f"{name} {np.degrees(log.q[row, j]):.3f}" in dom
    fingers = state["plots"][1]["values"]["left finger"]
    assert fingers == pytest.approx(1e3 * log.fingers[row, 0], abs=1e-4)
    assert INJECTED not in dom and '&lt;b id="injected"&gt;x&lt;/b&gt; 0.000' in dom


def test_the_arm_is_drawn_and_moves_with_the_timeline(
    log_page: tuple[Path, JointLog], tmp_path: Path
) -> None:
    path, log = log_page
    start = screenshot(path, "t=0", tmp_path)
    end = screenshot(path, f"t={log.time[-1]}", tmp_path)
    again = screenshot(path, "t=0", tmp_path)
    h, w, _ = start.shape
    view3d = (slice(int(0.15 * h), int(0.9 * h)), slice(0, w // 2))
    a, b = start[view3d].astype(int), end[view3d].astype(int)
    # The arm is drawn: dark grey links on a light background fill a good part of the view.
    dark = (a.max(axis=2) < 110).mean()
    assert dark > 0.01, f"only {dark:.2%} of the 3D view is arm-dark"
    changed = (np.abs(a - b).max(axis=2) > 40).mean()
    assert changed > 0.005, f"only {changed:.3%} of the 3D view changed between t=0 and the end"
    # The same time draws the same picture (what changed is the arm, not noise).
    assert (np.abs(a - again[view3d].astype(int)).max(axis=2) > 40).mean() < 0.001


def test_a_replay_draws_the_log_and_its_twin(tmp_path: Path) -> None:
    from rx150_env.twin.replay import replay

    log = _log()
    result = replay(log)
    path = view(result).save(tmp_path / "replay.html")
    row = 150
    state, _ = page_state(path, f"t={log.time[row]}&beside=1", tmp_path)
    model = load_model("scene")
    names = [tr["name"] for tr in state["tracks"]]
    assert names == ["log", "twin"]
    for track, q in zip(state["tracks"], (result.logged, result.simulated), strict=True):
        qpos = log_qpos(q, None, model)[row]
        np.testing.assert_allclose(track["qpos"][:5], qpos[:5], atol=1e-6)
        xpos = body_positions(model, qpos)
        for name in ("forearm_link", "gripper_link"):
            np.testing.assert_allclose(track["bodies"][name], xpos[model.body(name).id], atol=2e-6)
    err = state["plots"][1]["values"]
    for j, name in enumerate(ARM_JOINT_NAMES):
        want = np.degrees(result.simulated[row, j] - result.logged[row, j])
        assert err[name] == pytest.approx(want, abs=1e-4)
