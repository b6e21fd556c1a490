"""The shipped policies by name, and any run folder loaded as a policy.

The repository's ``agents/pretrained/`` folder ships inside the wheel as
``rx150_env/pretrained`` (package data, like ``assets/``), so an installed package evaluates
them by name: ``rx150 evaluate ppo_reach_relative``, or in Python::

    from rx150_env.rl.comparison import evaluate_run
    from rx150_env.rl.pretrained import load_policy

    evaluate_run("ppo_reach_relative")               # what rx150 evaluate prints and writes
    policy, cfg = load_policy("ppo_reach_relative")  # policy.predict(obs), cfg["env_id"]

A path that exists always wins over a name, so ``rx150 evaluate agents/pretrained/ppo_reach``
and a run folder of one's own are read as before. Nothing in a shipped folder is a pickle.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

from rx150_env.errors import ConfigError, LoadError

__all__ = ["pretrained_dir", "shipped_policies", "resolve_run", "load_policy"]

#: The file whose presence makes a shipped folder a policy: an SB3 run (``model.zip``), an
#: off-policy NumPy actor (``policy.npz``), a residual on a frozen actor (``residual.npz``,
#: ``rx150_env.rl.residual``) or a LeRobot checkpoint (``model.safetensors``, loaded by
#: ``rx150_env.demos.lerobot_policy`` in ``.venv-lerobot``).
_POLICY_FILES = ("model.zip", "policy.npz", "residual.npz", "model.safetensors")


def pretrained_dir() -> Path:
    """The folder of the shipped policies: inside an installed wheel, else the source tree's
    ``agents/pretrained``."""
    # As rx150_env.sim.assets: rx150_env.pretrained is a namespace package, resolved through
    # the parent (resources.files of a namespace is not a plain path).
    installed = Path(str(resources.files("rx150_env") / "pretrained"))
    if (installed / "README.md").is_file():
        return installed
    return Path(__file__).resolve().parents[2] / "agents" / "pretrained"


def shipped_policies() -> tuple[str, ...]:
    """Names of the shipped policies (folder names of ``pretrained_dir()``), sorted."""
    root = pretrained_dir()
    if not root.is_dir():
        return ()
    return tuple(
        sorted(p.name for p in root.iterdir() if any((p / f).is_file() for f in _POLICY_FILES))
    )


def resolve_run(run: str | Path) -> Path:
    """A run folder from a path or a shipped policy's name.

    An existing folder, or any path of more than one part (``runs/x``, ``/tmp/x``), is
    returned as it is (``load_policy`` then names what is missing there); a single name must
    be a folder here or a shipped policy (``shipped_policies()``).

    Raises:
        LoadError: a single name that is neither a folder here nor a shipped policy (the
            message lists the shipped names).
    """
    path = Path(run)
    name = str(run)
    if path.is_dir() or len(path.parts) != 1 or path.is_absolute():
        return path  # a path: the run loader names what is missing there
    if name in shipped_policies():
        return pretrained_dir() / name
    if path.exists():
        raise LoadError(f"{name} is a file, not a run folder")
    names = ", ".join(shipped_policies()) or "none installed"
    raise LoadError(f"{name!r} is neither a run folder nor a shipped policy ({names})")


def load_policy(
    run: str | Path,
    *,
    env_kwargs: dict[str, Any] | None = None,
    nominal: bool = False,
    trust_pickle: bool = False,
) -> tuple[Any, dict[str, Any]]:
    """``(policy, config)`` of a run folder or a shipped policy's name, as ``rx150 evaluate``
    loads it: ``policy.predict(obs, deterministic=True)`` acts on the raw observations of
    ``gymnasium.make(config["env_id"], **config["env_kwargs"])``.

    An SB3 run (``model.zip``) needs the ``train`` extra (Stable-Baselines3, torch); an
    off-policy actor (``policy.npz``) and a residual run (``residual.npz``) run on NumPy.

    Args:
        run: A run folder, or a name of ``shipped_policies()``.
        env_kwargs: Env keywords that replace the run's (``rx150 evaluate --env-kwargs``).
        nominal: Drop the run's ``randomize`` and ``model_params`` (``--nominal``).
        trust_pickle: Accept a legacy pickled ``vecnormalize.pkl``.

    Raises:
        LoadError: not a run folder or shipped name, or the run cannot be loaded safely.
    """
    from rx150_env.rl.offpolicy import is_actor_run, load_actor_run
    from rx150_env.rl.residual import is_residual_run, load_residual_run
    from rx150_env.rl.runs import check_not_lerobot

    folder = resolve_run(run)
    if is_residual_run(folder):  # a residual on a frozen actor, as plain NumPy
        try:
            return load_residual_run(folder, env_kwargs, nominal=nominal)
        except ConfigError as exc:
            raise LoadError(f"{folder}: {exc}") from None
    if is_actor_run(folder):  # an off-policy run: its actor as plain NumPy
        try:
            return load_actor_run(folder, env_kwargs, nominal=nominal)
        except ConfigError as exc:
            raise LoadError(f"{folder}: {exc}") from None
    check_not_lerobot(folder)
    try:
        from stable_baselines3.common.vec_env import VecNormalize
    except ImportError as exc:
        raise LoadError(
            f"{folder} is a Stable-Baselines3 run: it needs the train extra "
            "(pip install 'rx150-env[train]')"
        ) from exc

    from rx150_env.rl.evaluation import NormalizedPolicy
    from rx150_env.rl.training import load_run

    model, venv, cfg = load_run(
        folder, n_envs=1, env_kwargs=env_kwargs, nominal=nominal, trust_pickle=trust_pickle
    )
    vecnorm = venv if isinstance(venv, VecNormalize) else None
    venv.close()  # only the saved statistics are needed: the episodes run on plain envs
    return NormalizedPolicy(model, vecnorm), cfg
