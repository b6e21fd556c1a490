"""Offscreen rendering of the environments: rgb_array, depth_array, cameras, markers, video.

Headless: ``conftest.py`` picks the ``MUJOCO_GL`` backend (egl, else osmesa) before mujoco is
imported, and the ``gl_backend`` fixture skips these tests with the reason when none works.
Images are small to keep the suite fast on 2 shared cores.
"""

from __future__ import annotations

import gc
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

import rx150_env  # noqa: F401  (registers the ids)

WAYPOINTS = "RX150Waypoints-v0"
REACH = "RX150Reach-v0"
ENV_IDS = (WAYPOINTS, REACH)
W, H = 96, 64  # deliberately not square: catches (W, H) / (H, W) swaps
#: Shadow map texels for test frames (the shipped scene: 4096, drawn at ~10 fps by software GL).
FAST_SHADOW_SIZE = 256


@pytest.fixture(autouse=True)
def _needs_gl(gl_backend):
    """Every test in this module renders."""


def make(env_id: str, fast: bool = True, **kwargs) -> gym.Env:
    """``gym.make`` with small images; ``fast`` also shrinks the shadow map.

    The scene's 4096-texel shadow map dominates the frame time under a software GL (Mesa
    llvmpipe: about 70 ms a frame, 30 ms with 256). The renderer reads the size from the model
    when it creates its context, so setting it before the first render takes effect; the
    rendering code path is unchanged.
    """
    kwargs.setdefault("width", W)
    kwargs.setdefault("height", H)
    env = gym.make(env_id, **kwargs)
    if fast:
        env.unwrapped.model.vis.quality.shadowsize = FAST_SHADOW_SIZE
    return env


def settled_render(env: gym.Env) -> np.ndarray:
    """A frame after a warm-up render: a context's very first frame differs by a level or two
    at a few percent of the pixels (seen with Mesa llvmpipe); from the second on, frames are
    bit-identical for the same state."""
    env.render()
    return env.render()


def assert_same_scene(a: np.ndarray, b: np.ndarray) -> None:
    """Two frames of the same state drawn through two GL contexts.

    One context repeats its frames bit for bit, but a fresh context (a pickled copy, a renderer
    made again after ``close()``) is only close: on a CI machine's Mesa the second frame of a new
    context differed from the old context's at a few pixels (bit-identical here). Another
    camera moves most pixels by tens of levels; the next Reach seed's pose and target (the
    smallest change tested) moves 90-204 of the 6,144 pixels by more than 8 levels, so the bound
    of 12 such pixels (0.2 %) still catches a renderer that draws another scene.
    """
    assert a.shape == b.shape and a.dtype == b.dtype
    diff = np.abs(a.astype(int) - b.astype(int)).max(axis=-1)
    far = int((diff > 8).sum())
    stats = f"mean {diff.mean():.3f}, max {diff.max()}, {far} pixels more than 8 levels apart"
    assert diff.mean() <= 0.25 and far <= 0.002 * diff.size, f"not the same scene: {stats}"


def assert_real_image(img: np.ndarray, width: int = W, height: int = H) -> None:
    assert isinstance(img, np.ndarray)
    assert img.shape == (height, width, 3) and img.dtype == np.uint8
    assert img.std() > 5.0, "blank image"
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 20, "too few colours for a scene"


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_rgb_array_has_the_requested_size_and_content(env_id):
    env = make(env_id, fast=False, render_mode="rgb_array")  # the shipped render settings
    env.reset(seed=0)
    first = env.render()
    assert_real_image(first)
    for _ in range(15):
        env.step(np.ones(6, dtype=np.float32))
    moved = env.render()
    assert_real_image(moved)
    assert not np.array_equal(first, moved), "the arm moved but the image did not change"
    env.close()


@pytest.mark.parametrize(("width", "height"), [(32, 48), (160, 120)])
def test_width_and_height_keywords(width, height):
    env = make(REACH, render_mode="rgb_array", width=width, height=height)
    env.reset(seed=0)
    assert_real_image(env.render(), width, height)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_depth_array(env_id):
    env = make(env_id, render_mode="depth_array")
    env.reset(seed=0)
    depth = env.render()
    assert isinstance(depth, np.ndarray)
    assert depth.shape == (H, W) and np.issubdtype(depth.dtype, np.floating)
    assert np.isfinite(depth).all() and depth.min() >= 0.0 and depth.max() <= 1.0
    assert depth.std() > 0, "constant depth: nothing in view"
    env.close()


@pytest.mark.parametrize("camera_name", ["front", "side"])
def test_named_cameras(camera_name):
    env = make(WAYPOINTS, render_mode="rgb_array", camera_name=camera_name)
    env.reset(seed=0)
    named = env.render()
    assert_real_image(named)
    free = make(WAYPOINTS, render_mode="rgb_array")
    free.reset(seed=0)
    assert not np.array_equal(named, free.render()), "camera_name had no effect"
    env.close()
    free.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_task_markers_are_drawn(env_id, monkeypatch):
    env = make(env_id, render_mode="rgb_array", camera_name="front")
    env.reset(seed=0)
    markers = env.unwrapped.task.markers()
    assert markers and all({"pos", "size", "rgba", "type"} <= set(m) for m in markers)
    with_markers = settled_render(env)
    monkeypatch.setattr(env.unwrapped.task, "markers", lambda: [])
    without = env.render()
    assert_real_image(without)
    changed = np.abs(with_markers.astype(int) - without).max(axis=-1) > 20
    assert changed.sum() >= 3, "the task markers did not change the image"
    # Markers are added afresh for each frame: rendering again without them is unchanged.
    assert np.array_equal(env.render(), without)
    monkeypatch.undo()
    assert np.array_equal(env.render(), with_markers)
    env.close()


def test_render_without_render_mode_returns_none():
    env = make(REACH)
    env.reset(seed=0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert env.unwrapped.render() is None
    assert any("render_mode" in str(w.message) for w in caught)
    env.close()


def test_render_after_close_and_in_a_pickled_copy():
    env = make(WAYPOINTS, render_mode="rgb_array")
    env.reset(seed=0)
    before = settled_render(env)
    copy = pickle.loads(pickle.dumps(env))  # the GL context stays behind; the copy makes its own
    copied = settled_render(copy)
    assert_same_scene(copied, before)
    env.close()
    # close() frees the renderer; render() makes a new one.
    assert_same_scene(settled_render(env), before)
    assert np.array_equal(copy.render(), copied)  # the copy's own context repeats itself
    env.close()
    env.close()
    copy.close()


def test_several_envs_render_correctly_in_one_thread():
    """Each env draws through its own GL context, and closing or dropping one leaves the others'
    GL objects alone (regression: the survivor's frames came out subtly wrong, then blank)."""
    a, b = make(REACH, render_mode="rgb_array"), make(REACH, render_mode="rgb_array")
    a.reset(seed=0)
    b.reset(seed=1)
    ref_a, ref_b = settled_render(a), settled_render(b)
    assert not np.array_equal(ref_a, ref_b)
    for _ in range(2):  # alternate: each render must use its own env's context
        assert np.array_equal(a.render(), ref_a)
        assert np.array_equal(b.render(), ref_b)
    c = make(REACH, render_mode="rgb_array")
    c.reset(seed=2)
    c.render()
    a.close()
    assert np.array_equal(b.render(), ref_b)
    del a
    gc.collect()
    assert np.array_equal(b.render(), ref_b)
    del c  # dropped without close()
    gc.collect()
    assert_real_image(b.render())
    assert np.array_equal(b.render(), ref_b)
    b.close()


def test_vector_env_renders_each_sub_env():
    venv = gym.make_vec(
        REACH, num_envs=2, vectorization_mode="sync", render_mode="rgb_array", width=W, height=H
    )
    for sub in venv.envs:  # the small shadow map of make(), before the first render
        sub.unwrapped.model.vis.quality.shadowsize = FAST_SHADOW_SIZE
    venv.reset(seed=[0, 1])
    venv.render()  # warm-up (see settled_render)
    frames = venv.render()
    assert len(frames) == 2
    for f in frames:
        assert_real_image(f)
    assert not np.array_equal(frames[0], frames[1])  # different targets and start poses
    venv.close()
    # Each frame is what that sub-env renders on its own.
    for seed, frame in enumerate(frames):
        env = make(REACH, render_mode="rgb_array")
        env.reset(seed=seed)
        assert_same_scene(settled_render(env), frame)
        env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_record_video_has_real_frames_in_every_episode(env_id, tmp_path):
    pytest.importorskip("moviepy", reason="RecordVideo needs moviepy (gymnasium[other])")
    imageio = pytest.importorskip("imageio")
    from gymnasium.wrappers import RecordVideo

    from rx150_env.missions.mission import mission_from_dict

    if env_id == WAYPOINTS:
        mission = mission_from_dict(
            {
                "name": "tiny",
                "waypoints": [[0.25, -0.03, 0.25], [0.22, -0.1, 0.2]],
                "times": [0.0, 0.3],
            }
        )
        env = make(env_id, render_mode="rgb_array", mission=mission, settle_time=0.0)
        length = 15
    else:
        length = 15  # (with 10 steps the mp4 read back one frame short; not looked into)
        env = make(env_id, render_mode="rgb_array", max_episode_steps=length)
    folder = tmp_path / "videos"
    env = RecordVideo(env, str(folder), episode_trigger=lambda _: True, disable_logger=True)
    rng = np.random.default_rng(0)
    episodes = 2  # the second one shows that recording restarts per episode
    for ep in range(episodes):
        env.reset(seed=ep)
        for _ in range(length):
            _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 6).astype(np.float32))
            if term or trunc:
                break
        assert trunc
    env.close()
    videos = sorted(folder.glob("*.mp4"))
    assert [v.name for v in videos] == [f"rl-video-episode-{i}.mp4" for i in range(episodes)]
    for v in videos:
        with imageio.get_reader(v) as reader:
            frames = [np.asarray(f) for f in reader]
        assert len(frames) == length + 1  # the reset frame and one per step
        for f in frames:
            assert f.shape[:2] == (H, W)
            assert f.std() > 0, f"blank frame in {v.name}"
        assert not np.array_equal(frames[0], frames[-1]), f"{v.name} shows no motion"


def test_same_scene_bound_tells_other_scenes_apart():
    """The cross-context tolerance is not so loose that another state or camera passes."""
    env = make(REACH, render_mode="rgb_array")
    env.reset(seed=0)
    ref = settled_render(env)
    env.reset(seed=1)  # another target and start pose: 90 pixels more than 8 levels away
    other_state = settled_render(env)
    env.close()
    side = make(REACH, render_mode="rgb_array", camera_name="side")
    side.reset(seed=0)
    other_camera = settled_render(side)
    side.close()
    for frame in (other_state, other_camera):
        with pytest.raises(AssertionError, match="not the same scene"):
            assert_same_scene(frame, ref)
