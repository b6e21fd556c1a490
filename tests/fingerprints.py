"""Portable fingerprints of every registered configuration: what an id promises to keep.

A fingerprint is an id's spaces plus a fixed seeded episode (seeded random actions, one
autoreset): every reward, the observations at every ``OBS_EVERY``-th step, the last
observation, and ``is_success``. It is compared with a tolerance, never as a hash of float
bytes: the last bits of a step depend on which OpenBLAS kernel the machine picks (Haswell,
SkylakeX, Zen), so hashes of floats differ between x86-64 machines while the behaviour does
not. A change of reward, observation or dynamics moves these numbers by far more than the
tolerance, and the id's version must then be bumped (Gymnasium's convention) with an entry in
``CHANGELOG.md``.

``python tests/fingerprints.py`` records ``tests/data/fingerprints.json``. It keeps every
entry already there and refuses to change one that no longer matches: a behaviour change is
a new id version, not a new fingerprint under the old name.

The file names the MuJoCo release its entries were recorded on (``"mujoco"``). Every supported
release (``pyproject.toml``: 4.0.1 to 4.2) reproduces them within the tolerances today
(``make test-compat``). Where a later release moves an id beyond them while the id's own
behaviour did not change, ``python tests/fingerprints.py --this-mujoco`` records that
release's fingerprints under ``"by_mujoco"`` (its major.minor) beside the common ones, and
``stored_fingerprints`` gives each release its own.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from env_helpers import CONFIG_IDS, CONFIGS, quick_kwargs  # noqa: E402

STEPS = 40
OBS_EVERY = 4
SEED = 123
#: Float32 observations of order 1 (m, rad, rad/s) and float64 rewards: far above the last-bit
#: differences between BLAS kernels (measured below 1e-7), far below any behaviour change.
OBS_ATOL = 1e-5
REWARD_ATOL = 1e-6
RTOL = 1e-5
PATH = Path(__file__).resolve().parent / "data" / "fingerprints.json"


def _flat(obs: Any) -> np.ndarray:
    if isinstance(obs, dict):
        return np.concatenate([np.asarray(obs[k]).ravel() for k in sorted(obs)])
    return np.asarray(obs).ravel()


def record(env_id: str, kwargs: dict) -> dict:
    """The fingerprint of one configuration (an id and its keywords)."""
    env = gym.make(env_id, **quick_kwargs(env_id), **kwargs)
    actions = np.random.default_rng(0).uniform(-1, 1, (STEPS, 6))
    obs, _ = env.reset(seed=SEED)
    flat, rewards, success, ends = [_flat(obs)], [], [], []
    for t, a in enumerate(actions):
        obs, r, term, trunc, info = env.step(a)
        flat.append(_flat(obs))
        rewards.append(float(r))
        success.append(bool(info.get("is_success", False)))
        if term or trunc:
            ends.append(t)
            obs, _ = env.reset()
            flat.append(_flat(obs))
    spaces = {
        "observation_space": repr(env.observation_space),
        "action_space": repr(env.action_space),
    }
    env.close()
    obs32 = np.stack(flat).astype(np.float32)
    return {
        **spaces,
        "rewards": rewards,
        "success": success,
        "episode_ends": ends,
        "observations": obs32[::OBS_EVERY].astype(float).tolist(),
        "last_observation": obs32[-1].astype(float).tolist(),
    }


def mujoco_series(version: str) -> str:
    """A MuJoCo version's release series, ``"4.2"`` for ``"4.2.0"``."""
    return ".".join(version.split(".")[:2])


def stored_fingerprints(data: dict, mujoco_version: str) -> dict:
    """The fingerprints a MuJoCo release must reproduce: the file's ``configs``, with the
    entries recorded for that release's series (``by_mujoco``) in their place."""
    own = data.get("by_mujoco", {}).get(mujoco_series(mujoco_version), {})
    return {**data["configs"], **own}


def differences(expected: dict, got: dict) -> list[str]:
    """What differs between two fingerprints beyond the tolerances (empty when they match)."""
    out = [
        f"{k}: {expected[k]!r} != {got[k]!r}"
        for k in ("observation_space", "action_space", "success", "episode_ends")
        if expected[k] != got[k]
    ]
    for key, atol in (
        ("rewards", REWARD_ATOL),
        ("observations", OBS_ATOL),
        ("last_observation", OBS_ATOL),
    ):
        a, b = np.asarray(expected[key], float), np.asarray(got[key], float)
        if a.shape != b.shape:
            out.append(f"{key}: shape {a.shape} != {b.shape}")
        elif not np.allclose(a, b, rtol=RTOL, atol=atol):
            worst = float(np.max(np.abs(a - b)))
            out.append(f"{key}: differ by up to {worst:.3g} (atol {atol}, rtol {RTOL})")
    return out


def main(argv: list[str] | None = None) -> int:
    import mujoco

    args = sys.argv[1:] if argv is None else argv
    this_mujoco = "--this-mujoco" in args
    version = mujoco.__version__
    data = json.loads(PATH.read_text()) if PATH.exists() else {"configs": {}}
    data.setdefault("mujoco", version)
    by_mujoco = data.get("by_mujoco", {})
    old = stored_fingerprints(data, version)
    new, own = dict(data["configs"]), dict(by_mujoco.get(mujoco_series(version), {}))
    stale = []
    for name, (env_id, kwargs) in zip(CONFIG_IDS, CONFIGS, strict=True):
        fp = record(env_id, kwargs)
        if name in old and differences(old[name], fp):
            if this_mujoco and mujoco_series(version) != mujoco_series(data["mujoco"]):
                own[name] = fp  # this release moves the id; the common entry stays
            else:
                stale.append(f"{name}: " + "; ".join(differences(old[name], fp)))
        new.setdefault(name, fp)
    if own:
        by_mujoco[mujoco_series(version)] = own
    if stale:
        print(
            "behaviour changed; bump these ids' versions and write CHANGELOG.md:",
            *stale,
            sep="\n  ",
            file=sys.stderr,
        )
        return 1
    PATH.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=PATH.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        out = {"steps": STEPS, "seed": SEED, "mujoco": data["mujoco"], "configs": new}
        json.dump({**out, **({"by_mujoco": by_mujoco} if by_mujoco else {})}, f, indent=0)
    os.chmod(tmp, 0o644)
    os.replace(tmp, PATH)
    print(PATH)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
