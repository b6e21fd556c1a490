"""The trained actor as a plain NumPy archive, and the one run folder it ships in.

``save_actor`` writes a TQC actor's deterministic policy as ``policy.npz`` (weights, the
standardisation statistics and a JSON header; no pickle, no SB3 zip); ``ActorPolicy`` acts
through it with NumPy alone (what ``rx150 evaluate RUN`` runs, without torch or SB3);
``load_actor_run`` reads an off-policy run folder (``config.yaml`` + ``policy.npz``).
``grasp_yaw_features`` is the grasp-yaw feature the actor's extractor computes, one formula in
NumPy (here) and torch (``offpolicy.normalizing_extractor``).
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rx150_env.errors import ConfigError
from rx150_env.rl.offpolicy_config import load_offpolicy_config, validate_offpolicy_config
from rx150_env.yaml_io import write_atomic

__all__ = [
    "ACTOR_FILE",
    "GOAL_DELTA_SCALE",
    "ActorPolicy",
    "grasp_yaw_features",
    "save_actor",
    "is_actor_run",
    "load_actor_run",
]

ACTOR_FILE = "policy.npz"
_FORMAT = "rx150-actor-mlp-v1"
_MAX_ACTOR_BYTES = 64 << 20
#: m: the goal-minus-object feature of the normalising extractor, in these units.
GOAL_DELTA_SCALE = 0.02


def grasp_yaw_features(flat: Any, index: tuple[int, int, int], xp: Any) -> Any:
    """(n, 3) features of the wrist's remaining turn to line the pads up with the cube.

    ``e = wrap(waist - cube_yaw - wrist_yaw)`` into [-pi/4, pi/4) (the cube's faces repeat
    every pi/2; ``rx150_env.arm.grasp.top_down_roll``), as ``e / 0.1``, ``sin 4e``, ``cos 4e``.
    ``index``: the flat observation's indices of ``object_quat``'s first entry, the waist
    angle and the commanded wrist yaw. ``xp`` is ``numpy`` or ``torch`` (same formula)."""
    iq, iw, ir = index
    w, qx, qy, qz = (flat[:, iq + k] for k in range(4))
    yaw = (
        xp.atan2(2.0 * (qx * qy + w * qz), 1.0 - 2.0 * (qy * qy + qz * qz))
        if xp is not np
        else np.arctan2(2.0 * (qx * qy + w * qz), 1.0 - 2.0 * (qy * qy + qz * qz))
    )
    quarter = math.pi / 2
    e = (flat[:, iw] - yaw - flat[:, ir] + math.pi / 4) % quarter - math.pi / 4
    return (
        xp.stack([e / 0.1, xp.sin(4 * e), xp.cos(4 * e)], 1)
        if xp is not np
        else np.stack([e / 0.1, np.sin(4 * e), np.cos(4 * e)], 1)
    )


def save_actor(
    model: Any, path: str | Path, run_id: str, extra: dict[str, Any] | None = None
) -> None:
    """Write the actor's deterministic policy as ``policy.npz`` (weights + JSON header)."""
    from torch import nn

    actor = model.policy.actor
    keys = list(actor.features_extractor.extractors.keys())
    linears = [m for m in actor.latent_pi if isinstance(m, nn.Linear)] + [actor.mu]
    arrays = {}
    fe = actor.features_extractor
    if hasattr(fe, "obs_mean"):
        arrays["obs_mean"] = fe.obs_mean.detach().cpu().numpy().astype(np.float64)
        arrays["obs_std"] = fe.obs_std.detach().cpu().numpy().astype(np.float64)
    for i, lin in enumerate(linears):
        arrays[f"w{i}"] = lin.weight.detach().cpu().numpy().astype(np.float32)
        arrays[f"b{i}"] = lin.bias.detach().cpu().numpy().astype(np.float32)
    header = {
        "format": _FORMAT,
        "keys": keys,
        "layers": len(linears),
        "activation": "relu",
        "goal_delta_scale": GOAL_DELTA_SCALE if getattr(fe, "goal_delta", False) else None,
        "yaw_index": getattr(fe, "yaw_index", None),
        "run_id": run_id,
        **(extra or {}),
    }
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    write_atomic(Path(path), buf.getvalue())


class ActorPolicy:
    """A saved actor (``policy.npz``) acting through NumPy: SB3-style ``predict``.

    ``model`` is the policy itself and ``run_id`` the run's id, as ``rx150 evaluate`` reads
    them from the SB3 models.
    """

    def __init__(self, path: str | Path) -> None:
        path = Path(path)
        if path.stat().st_size > _MAX_ACTOR_BYTES:
            raise ConfigError(f"{path} is larger than {_MAX_ACTOR_BYTES} bytes")
        try:
            with np.load(path, allow_pickle=False) as data:
                header = json.loads(bytes(data["header"]).decode())
                if header.get("format") != _FORMAT:
                    raise ConfigError(
                        f"{path}: format must be {_FORMAT!r}; got {header.get('format')!r}"
                    )
                n = int(header["layers"])
                self.mean = data["obs_mean"] if "obs_mean" in data else None
                self.std = data["obs_std"] if "obs_std" in data else None
                self.weights = [
                    (data[f"w{i}"].astype(np.float64), data[f"b{i}"].astype(np.float64))
                    for i in range(n)
                ]
        except (KeyError, ValueError, json.JSONDecodeError) as exc:
            raise ConfigError(f"{path} is not an actor archive ({exc})") from None
        self.keys = list(header["keys"])
        self.run_id = header.get("run_id")
        self.header = header
        self.model = self
        self.path = path
        self._check_layers()

    def _check_layers(self) -> None:
        """Each layer's shapes follow the previous one's, the normalisation fits the first."""
        for i, (w, b) in enumerate(self.weights):
            if w.ndim != 2 or b.shape != (w.shape[0],):
                raise ConfigError(f"{self.path}: w{i} {w.shape} and b{i} {b.shape} do not fit")
            if i and w.shape[1] != self.weights[i - 1][0].shape[0]:
                raise ConfigError(
                    f"{self.path}: w{i} takes {w.shape[1]} inputs; w{i - 1} gives "
                    f"{self.weights[i - 1][0].shape[0]}"
                )
        if self.mean is not None and (self.std is None or self.mean.shape != self.std.shape):
            raise ConfigError(f"{self.path}: obs_mean and obs_std must have one shape")
        if self.std is not None and not np.all(self.std > 0):
            raise ConfigError(f"{self.path}: obs_std must be > 0")

    def _check_yaw_index(self, width: int) -> None:
        index = self.header.get("yaw_index")
        ok = (
            isinstance(index, list)
            and len(index) == 3
            and all(isinstance(i, int) and not isinstance(i, bool) for i in index)
            and 0 <= index[0] <= width - 4
            and all(0 <= i < width for i in index[1:])
        )
        if not ok:
            raise ConfigError(
                f"{self.path}: header yaw_index must be 3 indices of the {width}-wide "
                f"observation (the first at most {width - 4}); got {index!r}"
            )

    def act(self, obs: dict[str, NDArray]) -> NDArray:
        """Deterministic actions (n, a) for a batch of Dict observations (n, ...)."""
        x = np.concatenate(
            [np.asarray(obs[k], dtype=np.float64).reshape(len(obs[k]), -1) for k in self.keys],
            axis=1,
        )
        if self.mean is not None:
            if self.mean.shape != (x.shape[1],):
                raise ConfigError(
                    f"{self.path}: obs_mean has shape {self.mean.shape}; the observation "
                    f"gives {x.shape[1]} values"
                )
            x = (x - self.mean) / self.std
        scale = self.header.get("goal_delta_scale")
        if scale:
            delta = np.asarray(obs["desired_goal"], np.float64) - np.asarray(
                obs["achieved_goal"], np.float64
            )
            x = np.concatenate([x, delta.reshape(len(x), -1) / scale], axis=1)
        if self.header.get("yaw_index") is not None:
            flat = np.asarray(obs["observation"], np.float64).reshape(len(x), -1)
            self._check_yaw_index(flat.shape[1])
            x = np.concatenate(
                [x, grasp_yaw_features(flat, tuple(self.header["yaw_index"]), np)], 1
            )
        if x.shape[1] != self.weights[0][0].shape[1]:
            raise ConfigError(
                f"{self.path}: its first layer takes {self.weights[0][0].shape[1]} inputs; the "
                f"env's observation gives {x.shape[1]} (an actor of another env or layout?)"
            )
        for i, (w, b) in enumerate(self.weights):
            x = x @ w.T + b
            if i < len(self.weights) - 1:
                np.maximum(x, 0.0, out=x)
        return np.tanh(x)

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray, None]:
        """The action for one Dict observation (or a batch, leading axis)."""
        single = np.asarray(observation[self.keys[0]]).ndim == 1
        obs = {k: np.atleast_2d(observation[k]) for k in observation}
        out = self.act(obs).astype(np.float32)
        return (out[0] if single else out), None

    def reset(self) -> None:
        """Stateless."""


def is_actor_run(run_dir: str | Path) -> bool:
    """Whether a folder is an off-policy run shipped as ``policy.npz``."""
    return (Path(run_dir) / ACTOR_FILE).is_file()


def load_actor_run(
    run_dir: str | Path, env_kwargs: dict[str, Any] | None = None, nominal: bool = False
) -> tuple[ActorPolicy, dict[str, Any]]:
    """``(policy, config)`` of an off-policy run folder (``config.yaml`` + ``policy.npz``):
    its env keywords updated by ``env_kwargs``; ``nominal`` drops the randomisation and an
    identified arm first (as ``rx150 evaluate --nominal`` does for PPO runs)."""
    run = Path(run_dir)
    cfg = load_offpolicy_config(run / "config.yaml")
    if nominal:
        kept = {
            k: v for k, v in cfg["env_kwargs"].items() if k not in ("randomize", "model_params")
        }
        cfg = validate_offpolicy_config({**cfg, "env_kwargs": kept})
    if env_kwargs:
        cfg = validate_offpolicy_config({**cfg, "env_kwargs": {**cfg["env_kwargs"], **env_kwargs}})
    policy = ActorPolicy(run / ACTOR_FILE)
    if not math.isfinite(sum(float(np.abs(w).sum()) for w, _ in policy.weights)):
        raise ConfigError(f"{run / ACTOR_FILE} holds non-finite weights")
    return policy, cfg
