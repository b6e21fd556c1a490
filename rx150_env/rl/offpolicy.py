"""Off-policy learning with demonstrations for the goal tasks: TQC + HER, demos in every batch.

The pieces the pick-and-place recipe (``rx150_env.rl.offpolicy_training``) combines:

* ``validate_offpolicy_config`` (``rx150_env.rl.offpolicy_config``, importable from here): the
  config (``configs/tqc_her_pickplace.yaml``) checked completely before anything trains, every
  bad field named with its allowed range;
* ``make_offpolicy_env`` / ``make_tqc``: the collection env (``vec_env: dummy``, one world per
  env object, or ``vec_env: batch``, ``n_envs`` worlds stepped together by the batched env
  through ``rx150_env.rl.sb3_vec``) and the TQC model on it, with the update-to-data ratio
  ``utd_ratio`` (gradient steps per env step) turned into SB3's ``gradient_steps``; HER's
  relabelled rewards come from the env's one ``compute_reward`` either way;
* ``DemoShareReplayBuffer``: SB3's ``HerReplayBuffer`` plus a second HER buffer of expert
  episodes; every sampled batch holds exactly ``round(demo_fraction * batch_size)`` demo
  transitions (RLPD's symmetric sampling, 50:50 by default), both halves relabelled by HER;
* ``layer_norm_policy``: TQC's policy with LayerNorm after every hidden layer of each critic
  (RLPD's fix for critic over-estimation when the actor leaves the demonstrations' support);
* ``behaviour_clone``: regress the TQC actor's deterministic action onto expert actions
  (the BC pre-training of the BC + RL fine-tune route), ``dagger`` to relabel its own states;
* ``ActorPolicy`` / ``save_actor`` / ``load_actor_run``: the trained actor as a plain NumPy
  archive (``policy.npz``: weights plus a JSON header, no pickle) that ``rx150 evaluate``
  runs without torch or SB3.
"""

from __future__ import annotations

import functools
import io
import json
import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from rx150_env.errors import ConfigError, check_number
from rx150_env.rl.offpolicy_config import (
    MAX_UTD_RATIO,
    OFFPOLICY_DEFAULTS,
    load_offpolicy_config,
    update_to_data_ratio,
    validate_offpolicy_config,
)
from rx150_env.rl.rollout import rollout
from rx150_env.yaml_io import write_atomic

__all__ = [
    "OFFPOLICY_DEFAULTS",
    "ACTOR_FILE",
    "ActorPolicy",
    "read_mlp_archive",
    "DemoShareReplayBuffer",  # noqa: F822 (built on first use: module __getattr__)
    "behaviour_clone",
    "collect_episodes",
    "layer_norm_policy",
    "normalizing_extractor",
    "set_observation_stats",
    "grasp_yaw_features",
    "grasp_yaw_index",
    "load_actor_run",
    "is_actor_run",
    "save_actor",
    "validate_offpolicy_config",
    "load_offpolicy_config",
    "make_offpolicy_env",
    "make_tqc",
    "update_to_data_ratio",
    "MAX_UTD_RATIO",
]

ACTOR_FILE = "policy.npz"
_FORMAT = "rx150-actor-mlp-v1"
_MAX_ACTOR_BYTES = 64 << 20
#: m: the goal-minus-object feature of the normalising extractor, in these units.
GOAL_DELTA_SCALE = 0.02


def make_offpolicy_env(cfg: dict[str, Any], seed: int | None = None) -> tuple[Any, gym.Env]:
    """The collection env of a validated config, as an SB3 ``VecEnv``, and one registered
    single env of the same keywords (time limit included: for demonstrations and layouts).

    ``vec_env: dummy``: ``DummyVecEnv`` over ``n_envs`` single envs (``n_envs`` 1 is the
    one-world route); ``vec_env: batch``: ``n_envs`` worlds of the batched env in one
    ``BatchVecEnv``. World i starts from seed ``seed + i`` (default: the config's seed).
    """
    seed = cfg["seed"] if seed is None else seed
    if cfg["vec_env"] == "batch":
        from rx150_env.rl.sb3_vec import make_batch_vec_env

        venv = make_batch_vec_env(
            cfg["env_id"],
            cfg["env_kwargs"],
            cfg["n_envs"],
            seed,
            ("is_success",),
            nthread=cfg["physics_threads"],
        )
        # A registered single env beside it (its time limit, for demonstrations and layouts).
        return venv, gym.make(cfg["env_id"], **cfg["env_kwargs"])
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env(
        cfg["env_id"],
        n_envs=cfg["n_envs"],
        seed=seed,
        env_kwargs=cfg["env_kwargs"],
        monitor_kwargs={"info_keywords": ("is_success",)},
    )
    return venv, venv.envs[0]


def make_tqc(cfg: dict[str, Any], env: Any, single: gym.Env, demo_size: int | None = None) -> Any:
    """The TQC model of a validated config on the collection ``env`` (``make_offpolicy_env``):
    the demo-share HER buffer (``demo_size`` transitions of demonstrations; default: room for
    ``demos.episodes`` episodes and one more), the LayerNorm critic, the normalising
    extractor, and the actor frozen for its first ``actor_warmup`` updates."""
    from sb3_contrib import TQC
    from sb3_contrib.tqc.policies import MultiInputPolicy

    warmup = cfg["actor_warmup"]

    class WarmStartTQC(TQC):
        """TQC whose actor stays frozen (learning rate 0) for its first ``warmup`` updates."""

        def _update_learning_rate(self, optimizers: Any) -> None:
            super()._update_learning_rate(optimizers)
            if self._n_updates < warmup:
                for group in self.actor.optimizer.param_groups:
                    group["lr"] = 0.0

    t = dict(cfg["tqc"])
    n_demo = cfg["demos"]["episodes"]
    steps = single.spec.max_episode_steps if single.spec is not None else None
    if demo_size is None:
        # One episode more than the demonstrations: HER gives the episode that ends exactly
        # as its buffer wraps a length of 0 (it could never be sampled).
        demo_size = (max(n_demo, 1) + 1) * (steps or 150)
    extractor: dict[str, Any] = {}
    if cfg["normalize_obs"]:
        yaw = grasp_yaw_index(single) if cfg["grasp_yaw_features"] else None
        extractor = {
            "features_extractor_class": normalizing_extractor(),
            "features_extractor_kwargs": {"yaw_index": yaw},
        }
    return WarmStartTQC(
        layer_norm_policy() if cfg["critic_layer_norm"] else MultiInputPolicy,
        env,
        replay_buffer_class=_her_buffer_class(),
        replay_buffer_kwargs=dict(
            cfg["her"],
            demo_fraction=cfg["demos"]["fraction"] if n_demo else 0.0,
            demo_size=demo_size,
        ),
        policy_kwargs=dict(
            net_arch=cfg["net_arch"],
            n_critics=t.pop("n_critics"),
            n_quantiles=t.pop("n_quantiles"),
            **extractor,
        ),
        seed=cfg["seed"],
        verbose=0,
        **t,
    )


# Demonstrations ---------------------------------------------------------------------------
def collect_episodes(env: gym.Env, act: Any, seeds: list[int], label: Any = None) -> dict[str, Any]:
    """Run ``act(obs) -> action`` from each seed; returns the transitions and success.

    ``label(obs) -> action`` (an expert), if given, is stored as the action instead of the one
    taken (DAgger: the learner's states, the expert's actions). Returns a dict with
    ``episodes`` (a list of lists of (obs, action, reward, next_obs, terminated, truncated,
    info)) and ``success`` (per episode).
    """
    policy = _Acting(act)
    episodes, success = [], []
    for seed in seeds:
        steps, obs, info = [], None, {}
        for step in rollout(env, policy, seed, action_dtype=np.float32):
            if step.index:
                # DAgger: the expert labels the state the learner acted in (a Markov expert).
                stored = step.action if label is None else np.asarray(label(obs), np.float32)
                steps.append(
                    (obs, stored, step.reward, step.obs, step.terminated, step.truncated, step.info)
                )
            obs, info = step.obs, step.info
        episodes.append(steps)
        success.append(bool(info.get("is_success", False)))
    return {"episodes": episodes, "success": success}


class _Acting:
    """``act(obs) -> action`` as the ``predict`` that ``rollout`` calls (stateless)."""

    def __init__(self, act: Any) -> None:
        self.act = act

    def predict(self, obs: Any, deterministic: bool = True) -> tuple[Any, None]:
        return self.act(obs), None


def add_episodes(buffer: Any, episodes: list[list[tuple]]) -> None:
    """Put episodes into an SB3 (HER) replay buffer of one env, as its collection stores them:
    the last step ``done``, and ``TimeLimit.truncated`` when the time limit ended it."""
    for steps in episodes:
        for obs, action, reward, nxt, terminated, truncated, info in steps:
            done = terminated or truncated
            buffer.add(
                {k: v[None] for k, v in obs.items()},
                {k: v[None] for k, v in nxt.items()},
                action[None],
                np.array([reward]),
                np.array([done]),
                [{**info, "TimeLimit.truncated": truncated and not terminated}],
            )


@functools.cache
def _her_buffer_class() -> Any:
    from stable_baselines3 import HerReplayBuffer
    from stable_baselines3.common.type_aliases import DictReplayBufferSamples

    class DemoShareReplayBuffer(HerReplayBuffer):
        """``HerReplayBuffer`` whose every batch holds a fixed share of expert transitions.

        Args:
            demo_fraction: Share of each batch drawn from the demonstrations
                (``round(demo_fraction * batch_size)`` rows, first in the batch).
            demo_size: Capacity (transitions) of the demonstration buffer.
            *args, **kwargs: ``HerReplayBuffer``'s (the demonstrations are relabelled alike).
        """

        def __init__(
            self, *args: Any, demo_fraction: float = 0.5, demo_size: int = 100_000, **kwargs: Any
        ) -> None:
            self.demo_fraction = check_number(demo_fraction, "demo_fraction", 0.0, 1.0)
            super().__init__(*args, **kwargs)
            demo_kwargs = {**kwargs, "n_envs": 1}
            args = list(args)
            args[0] = check_number(demo_size, "demo_size", 150, 10**8, integer=True)
            self.demos = HerReplayBuffer(*args, **demo_kwargs)

        def add_demonstrations(self, episodes: list[list[tuple]]) -> None:
            """Store expert episodes (``collect_episodes``' format) in the demo buffer."""
            add_episodes(self.demos, episodes)

        def demo_count(self, batch_size: int) -> int:
            """Rows of a batch of ``batch_size`` drawn from the demonstrations."""
            if self.demos.size() == 0:
                return 0
            return int(round(self.demo_fraction * batch_size))

        def sample(self, batch_size: int, env: Any = None) -> DictReplayBufferSamples:
            n_demo = self.demo_count(batch_size)
            if n_demo == 0:
                return super().sample(batch_size, env)
            demo = self.demos.sample(n_demo, env)
            # Before the agent's first finished episode HER cannot sample it: demos only.
            if n_demo == batch_size or not np.any(self.ep_length > 0):
                if n_demo < batch_size:
                    demo = self.demos.sample(batch_size, env)
                return demo
            own = super().sample(batch_size - n_demo, env)
            import torch

            def cat(a: Any, b: Any) -> Any:
                if a is None:  # optional fields (discounts) neither buffer fills
                    return None
                if isinstance(a, dict):
                    return {k: torch.cat([a[k], b[k]]) for k in a}
                return torch.cat([a, b])

            return DictReplayBufferSamples(*(cat(x, y) for x, y in zip(demo, own, strict=True)))

    return DemoShareReplayBuffer


def __getattr__(name: str) -> Any:
    # SB3 is an optional extra: the buffer class is built on first use.
    if name == "DemoShareReplayBuffer":
        return _her_buffer_class()
    raise AttributeError(name)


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


def grasp_yaw_index(env: Any) -> tuple[int, int, int]:
    """``grasp_yaw_features``' indices in a PickPlace env's flat ``observation``."""
    layout = env.unwrapped.task.goal_layout
    return (layout["object_quat"].start, layout["joint_pos"].start, layout["ee_command"].start + 3)


@functools.cache
def normalizing_extractor() -> Any:
    """SB3's ``CombinedExtractor`` followed by a fixed affine map ``(x - mean) / std``.

    The statistics (from the demonstrations, set once by ``set_stats``) are buffers of the
    network, so the actor archive carries them; the positions the pick-and-place policy
    must resolve are millimetres, far below the raw inputs' spread. With goals in the
    observation, ``(desired_goal - achieved_goal) / GOAL_DELTA_SCALE`` follows as 3 more
    features (Fetch observes the object relative to the gripper; the goal relative to the
    object is what placing needs, and HER relabels it consistently)."""
    import torch
    from stable_baselines3.common.torch_layers import CombinedExtractor

    class NormalizedCombinedExtractor(CombinedExtractor):
        def __init__(
            self, observation_space: Any, yaw_index: tuple[int, int, int] | None = None
        ) -> None:
            super().__init__(observation_space)
            n = self._features_dim
            self.yaw_index = None if yaw_index is None else tuple(int(i) for i in yaw_index)
            self.register_buffer("obs_mean", torch.zeros(n))
            self.register_buffer("obs_std", torch.ones(n))
            self.goal_delta = {"achieved_goal", "desired_goal"} <= set(observation_space.spaces)
            if self.goal_delta:  # (desired - achieved) / GOAL_DELTA_SCALE as 3 more inputs
                self._features_dim += observation_space["desired_goal"].shape[0]
            if self.yaw_index is not None:
                self._features_dim += 3

        def set_stats(self, mean: NDArray, std: NDArray) -> None:
            self.obs_mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
            self.obs_std.copy_(torch.as_tensor(std, dtype=torch.float32))

        def forward(self, observations: Any) -> Any:
            x = (super().forward(observations) - self.obs_mean) / self.obs_std
            parts = [x]
            if self.goal_delta:
                delta = observations["desired_goal"] - observations["achieved_goal"]
                parts.append(delta.float() / GOAL_DELTA_SCALE)
            if self.yaw_index is not None:
                parts.append(grasp_yaw_features(observations["observation"], self.yaw_index, torch))
            return torch.cat(parts, dim=1) if len(parts) > 1 else x

    return NormalizedCombinedExtractor


def set_observation_stats(model: Any, episodes: list[list[tuple]]) -> None:
    """Set every normalising extractor of ``model`` (actor, critic, target) from episodes."""
    keys = list(model.policy.actor.features_extractor.extractors.keys())
    x = np.stack(
        [np.concatenate([np.ravel(st[0][k]) for k in keys]) for ep in episodes for st in ep]
    )
    mean, std = x.mean(axis=0), np.maximum(x.std(axis=0), 1e-3)
    for net in (model.policy.actor, model.policy.critic, model.policy.critic_target):
        if hasattr(net.features_extractor, "set_stats"):
            net.features_extractor.set_stats(mean, std)


def layer_norm_policy() -> Any:
    """TQC's ``MultiInputPolicy`` with LayerNorm after every hidden Linear of each critic."""
    from sb3_contrib.tqc.policies import MultiInputPolicy
    from torch import nn

    class LayerNormTQCPolicy(MultiInputPolicy):
        def make_critic(self, features_extractor: Any = None) -> Any:
            critic = super().make_critic(features_extractor)
            for i, net in enumerate(critic.q_networks):
                mods = list(net)
                layers: list[Any] = []
                for j, m in enumerate(mods):
                    layers.append(m)
                    if isinstance(m, nn.Linear) and j < len(mods) - 1:
                        layers.append(nn.LayerNorm(m.out_features))
                new = nn.Sequential(*layers).to(self.device)
                setattr(critic, f"qf{i}", new)
                critic.q_networks[i] = new
            return critic

    return LayerNormTQCPolicy


# Behaviour cloning ------------------------------------------------------------------------
def behaviour_clone(
    model: Any, episodes: list[list[tuple]], epochs: int, batch_size: int, lr: float, seed: int
) -> list[float]:
    """Regress the TQC actor's deterministic action (tanh of its mean) onto the stored actions
    by mean squared error; returns the loss per epoch. Only the actor (and its features)
    change; ``log_std`` keeps its initialisation."""
    import torch

    obs = {k: np.stack([s[0][k] for ep in episodes for s in ep]) for k in episodes[0][0][0]}
    act = np.stack([s[1] for ep in episodes for s in ep]).astype(np.float32)
    act = np.clip(act, -0.999, 0.999)  # tanh's range, open
    actor = model.policy.actor
    opt = torch.optim.Adam([p for n, p in actor.named_parameters() if "log_std" not in n], lr=lr)
    obs_t = {k: torch.as_tensor(v, device=model.device) for k, v in obs.items()}
    act_t = torch.as_tensor(act, device=model.device)
    rng = np.random.default_rng(seed)
    n = len(act)
    losses = []
    actor.set_training_mode(True)
    for _ in range(epochs):
        order = rng.permutation(n)
        total = 0.0
        for start in range(0, n, batch_size):
            idx = torch.as_tensor(order[start : start + batch_size], device=model.device)
            batch = {k: v[idx] for k, v in obs_t.items()}
            mean, _, _ = actor.get_action_dist_params(batch)
            loss = ((torch.tanh(mean) - act_t[idx]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        losses.append(total / n)
    actor.set_training_mode(False)
    return losses


# The shipped actor ------------------------------------------------------------------------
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


def read_mlp_archive(
    path: Path,
    fmt: str,
    max_bytes: int,
    what: str,
    *,
    required: tuple[str, ...] = (),
    optional: tuple[str, ...] = (),
) -> tuple[dict[str, Any], list[tuple[NDArray, NDArray]], dict[str, Any]]:
    """Read a NumPy MLP archive (no pickle): its JSON ``header`` (whose ``format`` must be
    ``fmt``), the float64 ``(w_i, b_i)`` of its ``header["layers"]`` layers, and the arrays
    named in ``required`` and ``optional`` (``None`` when absent).

    Raises:
        ConfigError: a file over ``max_bytes``, another format, or a missing or unreadable
            part (``what`` names the archive's kind: "an actor", "a residual").
    """
    if path.stat().st_size > max_bytes:
        raise ConfigError(f"{path} is larger than {max_bytes} bytes")
    try:
        with np.load(path, allow_pickle=False) as data:
            header = json.loads(bytes(data["header"]).decode())
            if header.get("format") != fmt:
                raise ConfigError(f"{path}: format must be {fmt!r}; got {header.get('format')!r}")
            weights = [
                (data[f"w{i}"].astype(np.float64), data[f"b{i}"].astype(np.float64))
                for i in range(int(header["layers"]))
            ]
            extra = {k: data[k] for k in required}
            extra.update({k: data[k] if k in data else None for k in optional})
    except (KeyError, ValueError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{path} is not {what} archive ({exc})") from None
    return header, weights, extra


class ActorPolicy:
    """A saved actor (``policy.npz``) acting through NumPy: SB3-style ``predict``.

    ``model`` is the policy itself and ``run_id`` the run's id, as ``rx150 evaluate`` reads
    them from the SB3 models.
    """

    def __init__(self, path: str | Path) -> None:
        path = Path(path)
        header, self.weights, extra = read_mlp_archive(
            path, _FORMAT, _MAX_ACTOR_BYTES, "an actor", optional=("obs_mean", "obs_std")
        )
        self.mean, self.std = extra["obs_mean"], extra["obs_std"]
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
        return self.forward(self.inputs(obs))

    def inputs(self, obs: dict[str, NDArray]) -> NDArray:
        """The network's input rows (n, first layer's width) for a batch of Dict observations:
        standardised, with the goal-delta and grasp-yaw features (what a residual reads)."""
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
        return x

    def forward(self, x: NDArray) -> NDArray:
        """The network's actions (n, a) for input rows ``x`` from ``inputs``."""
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
