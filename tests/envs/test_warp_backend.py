"""The MuJoCo Warp backend of the batched env (``backend="warp"``) on Warp's CPU device.

It must equal the ``mujoco`` backend (``mujoco.batch``, itself bit for bit the single env) to
float32 accuracy over episodes with resets, domain randomisation, a command delay's history
and a diverged world; the ``mujoco-warp`` / ``mujoco`` release pairing is checked; a second
process loads every kernel from the project's cache instead of compiling it.

Kernels compile once per model (minutes on two cores) into the cache, so the module holds one
env pair per model and keeps its steps few. All tests share one xdist group, so that under
``make test`` (``--dist loadgroup``) one worker compiles and the others do not wait on the
same kernels. ``-m "not warp"`` leaves them out.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from env_helpers import short_mission

import rx150_env  # noqa: F401  (registers the ids)
from rx150_env.errors import ConfigError
from rx150_env.sim.params import ModelParams

pytest.importorskip("mujoco_warp", reason="the warp extra (pip install -e '.[warp]')")

from rx150_env.envs import warp_setup  # noqa: E402

pytestmark = [pytest.mark.warp, pytest.mark.xdist_group("warp")]

#: Tolerances of the warp backend against the mujoco one (float32 physics; 100-200 control
#: steps of random actions): positions (rad, m), velocities (rad/s, m/s), rewards.
POS_TOL = 2e-4
VEL_TOL = 0.2
REWARD_TOL = 2e-4
#: Waypoints on the same model: one world jumps from ~1e-5 to ~4e-3 rad within three steps
#: in its second episode (a discrete event, likely a constraint switching on a step apart
#: in float32), so its positions hold to 1e-2 and the rest follows.
WAYPOINTS_TOLS = (1e-2, 1.0, 0.1)
#: Observation blocks that are velocities (the looser tolerance).
VEL_BLOCKS = {"joint_vel", "object_linvel", "object_angvel", "ref_vel", "q_ref_vel"}

DELAYED = ModelParams.nominal().replace(delay=0.01)
# One model per case (the kernels of a model compile once): the delayed RX150 (a history
# buffer), randomised per world.
REACH_KW = {"randomize": "default", "model_params": DELAYED}
N = 3
BROKEN = 1


def _pair(env_id: str, kwargs: dict):
    common = {"num_envs": N, "vectorization_mode": "vector_entry_point", **kwargs}
    warp = gym.make_vec(env_id, backend="warp", device="cpu", **common)
    ref = gym.make_vec(env_id, nthread=1, **common)
    return warp, ref


def _close(a, b, path: str, tol: float, vel_tol: float = VEL_TOL) -> None:
    """Infos, observations: floats to ``tol``, everything else equal."""
    if a is None or b is None:
        assert a is b, f"{path}: {a!r} vs {b!r}"
        return
    if isinstance(a, dict):
        assert set(a) == set(b), f"{path}: keys differ: {sorted(set(a) ^ set(b))}"
        for k in a:
            if k == "physics_error":  # the warp backend has no warning counters to name
                assert [x is None for x in a[k]] == [x is None for x in b[k]], path
                assert all("MuJoCo diverged" in x for x in a[k] if x is not None), a[k]
                continue
            _close(a[k], b[k], f"{path}.{k}", vel_tol if "vel" in k else tol, vel_tol)
        return
    if isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _close(x, y, f"{path}[{i}]", tol, vel_tol)
        return
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape and a.dtype == b.dtype, f"{path}: {a.shape}/{a.dtype} vs {b.shape}"
    if a.dtype == object:
        for i, (x, y) in enumerate(zip(a.tolist(), b.tolist(), strict=True)):
            _close(x, y, f"{path}[{i}]", tol, vel_tol)
    elif a.dtype.kind == "f":
        np.testing.assert_allclose(a, b, rtol=0, atol=tol, err_msg=path)
    else:
        assert np.array_equal(a, b), path


def _compare_obs(env, a, b, path: str, pos_tol=POS_TOL, vel_tol=VEL_TOL) -> dict[str, float]:
    """Each observation block within its tolerance; returns the largest difference of each."""
    layout = env.unwrapped.obs_layout
    out = {}
    for name in layout.names:
        d = float(np.abs(a[:, layout[name]] - b[:, layout[name]]).max())
        tol = vel_tol if name in VEL_BLOCKS or name.endswith("vel") else pos_tol
        assert d <= tol, f"{path}: block {name} differs by {d} > {tol}"
        out[name] = d
    return out


def _run(
    env_id: str,
    kwargs: dict,
    steps: int,
    min_ends: int,
    break_at: int,
    tols: tuple[float, float, float] = (POS_TOL, VEL_TOL, REWARD_TOL),
) -> dict[str, float]:
    """Step both backends with the same random actions; every observation block, reward and
    info within ``tols`` (positions, velocities, rewards), flags equal. Returns the largest
    difference of each observation block."""
    warp, ref = _pair(env_id, kwargs)
    assert warp.unwrapped.backend == "warp" and ref.unwrapped.backend == "mujoco"
    ow, iw = warp.reset(seed=7)
    orf, irf = ref.reset(seed=7)
    pos_tol, vel_tol, reward_tol = tols
    worst = _compare_obs(warp, ow, orf, "reset obs", pos_tol, vel_tol)
    _close(iw, irf, "reset info", POS_TOL)  # the draws themselves: exactly the same
    rng = np.random.default_rng(3)
    ends = 0
    for t in range(steps):
        a = rng.uniform(-1.1, 1.1, (N, 6))
        if t == break_at:  # blow one world up in both (not on an autoreset step)
            warp.unwrapped.robot.qvel[BROKEN] = 1e30
            ref.unwrapped.robot.qvel[BROKEN] = 1e30
        ow, rw, tw, trw, iw = warp.step(a)
        orf, rr, tr, trr, irf = ref.step(a)
        d = _compare_obs(warp, ow, orf, f"step {t}", pos_tol, vel_tol)
        worst = {k: max(v, d[k]) for k, v in worst.items()}
        np.testing.assert_allclose(rw, rr, rtol=0, atol=reward_tol, err_msg=f"step {t}")
        assert np.array_equal(tw, tr) and np.array_equal(trw, trr), f"step {t}"
        _close(iw, irf, f"step {t} info", max(pos_tol, reward_tol), vel_tol)
        if t == break_at:
            assert tw[BROKEN] and "MuJoCo diverged" in iw["physics_error"][BROKEN]
            assert iw["_physics_error"].sum() == 1
        ends += int((tr | trr).sum())
    assert ends >= min_ends
    warp.close()
    ref.close()
    return worst


def test_versions_must_be_of_one_release_series():
    warp_setup.check_versions("4.0.1", "4.0.0")  # the pinned pair
    with pytest.raises(ImportError, match=r"mujoco-warp 4\.0\.0 does not match mujoco 4\.2\.0"):
        warp_setup.check_versions("4.2.0", "4.0.0")
    have = warp_setup.versions()
    warp_setup.check_versions(have["mujoco"], have["mujoco-warp"])  # what is installed
    series = ".".join(have["mujoco"].split(".")[:2])
    assert series in warp_setup.WARP_EXTRAS  # a supported series, installed by its extra
    with pytest.raises(ImportError, match=r"rx150-env\[warp42\]"):  # the hint names the extra
        warp_setup.check_versions("4.2.0", "4.0.0")


def test_the_setup_check_fails_on_a_mismatch(monkeypatch, capsys):
    """``python -m rx150_env.envs.warp_setup`` (scripts/setup.sh runs it) exits 1 on a
    mismatched pair and says which, 0 on the installed one."""
    assert warp_setup.main() == 0
    assert "mujoco-warp" in capsys.readouterr().out
    monkeypatch.setattr(
        warp_setup,
        "versions",
        lambda: {"mujoco": "4.2.0", "mujoco-warp": "4.0.0", "warp-lang": "1"},
    )
    assert warp_setup.main() == 1
    assert "does not match mujoco 4.2.0" in capsys.readouterr().err
    setup = Path(__file__).resolve().parents[2] / "scripts" / "setup.sh"
    assert "-m rx150_env.envs.warp_setup" in setup.read_text(encoding="utf-8")


def test_bad_backend_arguments_are_refused_by_name():
    with pytest.raises(ConfigError, match=r"backend must be one of \('mujoco', 'warp'\)"):
        gym.make_vec("RX150Reach-v0", 2, vectorization_mode="vector_entry_point", backend="x")
    with pytest.raises(ConfigError, match="nthread is for backend='mujoco'"):
        gym.make_vec(
            "RX150Reach-v0", 2, vectorization_mode="vector_entry_point", backend="warp", nthread=2
        )
    with pytest.raises(ConfigError, match="device is for backend='warp'"):
        gym.make_vec("RX150Reach-v0", 2, vectorization_mode="vector_entry_point", device="cpu")


def test_reach_randomized_and_delayed_equals_the_mujoco_backend():
    """Two Reach episodes per world (100 steps each) with per-world randomisation (model
    fields, calibration, observation noise), a 10 ms command delay, and a diverged world."""
    worst = _run("RX150Reach-v0", REACH_KW, steps=205, min_ends=N * 2, break_at=130)
    assert worst["joint_pos"] > 0.0  # float32: not bit for bit (the test would be vacuous)


def test_waypoints_equals_the_mujoco_backend():
    """Waypoints (the per-step reference, the waypoint bonuses, the episode score at the end)
    on the same model, randomised, 1 s missions (two episodes per world)."""
    kwargs = {**REACH_KW, "mission": short_mission(), "settle_time": 0.1}
    _run("RX150Waypoints-v0", kwargs, steps=110, min_ends=N, break_at=70, tols=WAYPOINTS_TOLS)


def test_device_arrays_and_fields_mujoco_warp_cannot_batch():
    """``device_arrays=True`` hands torch tensors (on the CPU device: the NumPy buffers
    themselves) and takes torch actions; a model field MuJoCo Warp has no per-world values
    for, and ``set_models``, are refused by name."""
    torch = pytest.importorskip("torch")
    env = gym.make_vec(
        "RX150Reach-v0",
        2,
        vectorization_mode="vector_entry_point",
        backend="warp",
        device="cpu",
        device_arrays=True,
        **REACH_KW,
    )
    obs, _ = env.reset(seed=0)
    assert isinstance(obs, torch.Tensor) and obs.dtype == torch.float32 and obs.shape[0] == 2
    obs, r, te, tr, _ = env.step(torch.zeros(2, 6))
    assert r.dtype == torch.float64 and te.dtype == torch.bool and tr.shape == (2,)
    state = env.unwrapped.physics_state()
    robot = env.unwrapped.robot
    assert state["qpos"].shape == robot.qpos.shape and state["qpos"].dtype == torch.float32
    np.testing.assert_allclose(state["qpos"].numpy(), robot.qpos, rtol=0, atol=1e-6)
    physics = robot.physics
    with pytest.raises(
        ConfigError, match="no per-world values of the model field 'actuator_length0'"
    ):
        physics.expand("actuator_length0")
    with pytest.raises(ConfigError, match="set_models is not supported by the warp backend"):
        physics.set_models(None)
    env.close()


def test_a_second_process_loads_every_kernel_from_the_cache():
    """The kernels the tests above compiled are in the project's cache: a fresh process with
    the same model compiles none (Warp logs each module as ``(compiled)`` or ``(cached)``)."""
    script = textwrap.dedent(
        f"""
        import gymnasium as gym, numpy as np
        import rx150_env
        from rx150_env.sim.params import ModelParams
        from rx150_env.envs.warp_setup import cache_dir
        print("CACHE", cache_dir())
        kw = {{"randomize": "default", "model_params": ModelParams.nominal().replace(delay=0.01)}}
        env = gym.make_vec("RX150Reach-v0", {N}, vectorization_mode="vector_entry_point",
                           backend="warp", device="cpu", **kw)
        env.reset(seed=0)
        env.step(np.zeros(({N}, 6)))
        """
    )
    env = {**os.environ, "RX150_WARP_VERBOSE": "1", "MUJOCO_GL": "disable"}
    for _ in range(2):  # the first fills the cache if this test runs alone
        res = subprocess.run(
            [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=900
        )
        out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]
    assert f"CACHE {warp_setup.cache_dir()}" in out
    compiled = [line for line in out.splitlines() if "(compiled)" in line]
    cached = [line for line in out.splitlines() if "(cached)" in line]
    assert not compiled, f"{len(compiled)} modules compiled again: {compiled[:3]}"
    assert len(cached) >= 20, out[-3000:]
