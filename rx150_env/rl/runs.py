"""A training run's folder on disk, read without executing anything from it.

A run folder holds ``config.yaml`` (the resolved config), ``model.zip`` (SB3), the
normalisation statistics ``vecnormalize.npz`` and ``eval.json``; ``checkpoints/`` holds
``model_<N>_steps.zip`` with ``model_vecnormalize_<N>_steps.npz``. Every one of these files
carries the run's id (``run_id``), so files of two runs mixed in one folder (an interrupted
rerun beside an old run) are detected and refused.

Loading is safe by construction:

* the statistics are a plain ``.npz`` (``allow_pickle=False``) with a JSON header;
* SB3's ``model.zip`` stores some entries of its ``data`` as cloudpickle. ``load_ppo`` reads
  ``data`` as JSON first and passes a replacement for *every* pickled entry through SB3's
  ``custom_objects``, so SB3 never unpickles anything; an entry it cannot replace is refused.
  The weights are read by ``torch.load(weights_only=True)`` inside SB3;
* a legacy ``vecnormalize.pkl`` (a pickle: loading it can run any code) is read only when the
  caller passes ``trust_pickle=True`` (``--trust-pickle`` on the command line), and
  ``convert_legacy_run`` rewrites such a run in the safe format once.
"""

from __future__ import annotations

import json
import math
import pickle
import re
import uuid
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from rx150_env.errors import ConfigError, LoadError

__all__ = [
    "CONFIG_FILE",
    "MODEL_FILE",
    "STATS_FILE",
    "LEGACY_STATS_FILE",
    "EVAL_FILE",
    "FINETUNE_FILE",
    "check_run_name",
    "check_not_lerobot",
    "new_run_id",
    "save_normalization",
    "load_normalization",
    "read_normalization_meta",
    "load_legacy_normalization",
    "read_model_data",
    "model_run_id",
    "load_ppo",
    "check_same_run",
    "stamp_model_zip",
    "convert_legacy_run",
]

CONFIG_FILE = "config.yaml"
MODEL_FILE = "model.zip"
STATS_FILE = "vecnormalize.npz"
LEGACY_STATS_FILE = "vecnormalize.pkl"
EVAL_FILE = "eval.json"
#: Where a fine-tuned run started (``rx150 train --init-from``).
FINETUNE_FILE = "finetune.json"
#: ``format`` field of the statistics file.
STATS_FORMAT = "rx150-vecnormalize-1"
#: Largest ``data`` entry of a model.zip read (bytes); SB3 writes a few kB.
MAX_MODEL_DATA_BYTES = 16 * 1024 * 1024
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]*")
_MAX_NAME = 100
#: Why pickles are refused, for the messages.
PICKLE_WHY = (
    "it is a pickle, and loading a pickle can run arbitrary code; pass --trust-pickle "
    "(trust_pickle=True) only for a run you made yourself, or convert it once with "
    "`rx150 convert RUN_DIR --trust-pickle`"
)


def check_run_name(name: Any) -> str:
    """A run name is a plain folder name: letters, digits, ``_ . + -``; not ``.``/``..``.

    Raises:
        ConfigError: separators, a leading dot, empty, or longer than 100 characters.
    """
    if not (
        isinstance(name, str)
        and 0 < len(name) <= _MAX_NAME
        and _NAME.fullmatch(name)
        and name not in (".", "..")
    ):
        raise ConfigError(
            f"config field 'name': a run name must be a plain folder name of 1-{_MAX_NAME} "
            "letters, digits and '_.+-', not starting with '.' or '-' (no '/', '\\', '.' or "
            f"'..'); got {name!r}"
        )
    return name


def new_run_id() -> str:
    """A fresh id for one run (random: two runs of the same config must still differ)."""
    return uuid.uuid4().hex


# --------------------------------------------------------------------------------------------
# normalisation statistics


def _rms_arrays(prefix: str, rms: Any) -> dict[str, np.ndarray]:
    return {
        f"{prefix}mean": np.asarray(rms.mean, dtype=np.float64),
        f"{prefix}var": np.asarray(rms.var, dtype=np.float64),
        f"{prefix}count": np.asarray(rms.count, dtype=np.float64),
    }


def save_normalization(vec_normalize: Any, path: str | Path, run_id: str | None) -> None:
    """Write a ``VecNormalize``'s statistics and settings to ``path`` (``.npz``, no pickle)."""
    obs_rms = getattr(vec_normalize, "obs_rms", None)
    obs_keys = sorted(obs_rms) if isinstance(obs_rms, dict) else None
    meta = {
        "format": STATS_FORMAT,
        "run_id": run_id,
        "norm_obs": bool(vec_normalize.norm_obs),
        "norm_reward": bool(vec_normalize.norm_reward),
        "clip_obs": float(vec_normalize.clip_obs),
        "clip_reward": float(vec_normalize.clip_reward),
        "gamma": float(vec_normalize.gamma),
        "epsilon": float(vec_normalize.epsilon),
        "norm_obs_keys": None
        if vec_normalize.norm_obs_keys is None
        else list(vec_normalize.norm_obs_keys),
        "obs_keys": obs_keys,
        "has_obs_rms": obs_rms is not None,
    }
    arrays: dict[str, np.ndarray] = {"meta": np.array(json.dumps(meta, sort_keys=True))}
    if isinstance(obs_rms, dict):
        for key in obs_keys or []:
            arrays.update(_rms_arrays(f"obs/{key}/", obs_rms[key]))
    elif obs_rms is not None:
        arrays.update(_rms_arrays("obs/", obs_rms))
    arrays.update(_rms_arrays("ret/", vec_normalize.ret_rms))
    path = Path(path)
    with path.open("wb") as f:  # a file object: np.savez would append ".npz" to a str path
        np.savez(f, **arrays)


def _read_npz(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        meta = json.loads(str(arrays.pop("meta")[()]))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:
        raise LoadError(f"{path}: not a normalisation statistics file ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != STATS_FORMAT:
        raise LoadError(f"{path}: not a normalisation statistics file of format {STATS_FORMAT}")
    return meta, arrays


def read_normalization_meta(path: str | Path) -> dict[str, Any]:
    """The JSON header of a statistics file (``run_id``, settings)."""
    return _read_npz(Path(path))[0]


def _set_rms(rms: Any, arrays: dict[str, np.ndarray], prefix: str, path: Path) -> None:
    for field in ("mean", "var", "count"):
        key = f"{prefix}{field}"
        if key not in arrays:
            raise LoadError(f"{path}: {key} is missing")
        value = arrays[key]
        want = np.shape(getattr(rms, field))
        if value.shape != want or value.dtype != np.float64 or not np.all(np.isfinite(value)):
            raise LoadError(
                f"{path}: {key} must be finite float64 of shape {want} (the env's observation "
                f"space); got {value.dtype} {value.shape}"
            )
        if field in ("var", "count") and np.any(value < 0):
            raise LoadError(f"{path}: {key} must be >= 0 (a {field}); got {float(np.min(value))}")
        setattr(rms, field, value.copy() if value.ndim else float(value))


#: The statistics' settings and their allowed ranges (low, high, low excluded).
_STATS_SETTINGS = {
    "clip_obs": (0.0, 1e6, True),
    "clip_reward": (0.0, 1e6, True),
    "gamma": (0.0, 1.0, False),
    "epsilon": (0.0, 1.0, True),
}


def _check_settings(meta: dict[str, Any], path: Path) -> None:
    for key, (low, high, low_open) in _STATS_SETTINGS.items():
        value = meta.get(key)
        ok = (
            isinstance(value, (int, float))
            and not isinstance(value, bool)
            and math.isfinite(value)
            and (value > low if low_open else value >= low)
            and value <= high
        )
        if not ok:
            bracket = "(" if low_open else "["
            raise LoadError(f"{path}: {key} must be in {bracket}{low:g}, {high:g}]; got {value!r}")
    for key in ("norm_obs", "norm_reward"):
        if not isinstance(meta.get(key), bool):
            raise LoadError(f"{path}: {key} must be true or false; got {meta.get(key)!r}")


def load_normalization(path: str | Path, venv: Any) -> Any:
    """Wrap ``venv`` in a frozen ``VecNormalize`` (``training=False``, raw rewards) with the
    statistics of ``path``.

    Raises:
        LoadError: not a statistics file, or shapes that do not fit ``venv``.
    """
    from stable_baselines3.common.vec_env import VecNormalize

    path = Path(path)
    meta, arrays = _read_npz(path)
    _check_settings(meta, path)
    try:
        vn = VecNormalize(
            venv,
            training=False,
            norm_obs=bool(meta["norm_obs"]),
            norm_reward=False,
            clip_obs=float(meta["clip_obs"]),
            clip_reward=float(meta["clip_reward"]),
            gamma=float(meta["gamma"]),
            epsilon=float(meta["epsilon"]),
            norm_obs_keys=meta["norm_obs_keys"],
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise LoadError(f"{path}: settings do not fit the env: {exc}") from None
    obs_rms = getattr(vn, "obs_rms", None)
    if isinstance(obs_rms, dict):
        if sorted(obs_rms) != meta.get("obs_keys"):
            raise LoadError(f"{path}: observation keys {meta.get('obs_keys')} != {sorted(obs_rms)}")
        for key, rms in obs_rms.items():
            _set_rms(rms, arrays, f"obs/{key}/", path)
    elif obs_rms is not None:
        _set_rms(obs_rms, arrays, "obs/", path)
    _set_rms(vn.ret_rms, arrays, "ret/", path)
    return vn


def load_legacy_normalization(path: str | Path, venv: Any, trust_pickle: bool) -> Any:
    """SB3's pickled ``VecNormalize`` (frozen, raw rewards), only with ``trust_pickle``.

    Raises:
        LoadError: without ``trust_pickle`` (saying why), or an unreadable pickle.
    """
    path = Path(path)
    if not trust_pickle:
        raise LoadError(f"{path} is not loaded: {PICKLE_WHY}")
    from stable_baselines3.common.vec_env import VecNormalize

    try:
        vn = VecNormalize.load(str(path), venv)
    except Exception as exc:  # noqa: BLE001  (a trusted pickle can still be corrupt)
        raise LoadError(f"{path}: cannot be unpickled: {exc}") from None
    vn.training = False
    vn.norm_reward = False
    return vn


# --------------------------------------------------------------------------------------------
# SB3 models


def read_model_data(path: str | Path) -> dict[str, Any]:
    """The ``data`` entry of an SB3 ``model.zip`` as JSON (pickled entries left as strings)."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as archive:
            info = archive.getinfo("data")
            if info.file_size > MAX_MODEL_DATA_BYTES:
                raise LoadError(
                    f"{path}: its data entry is {info.file_size} bytes; the limit is "
                    f"{MAX_MODEL_DATA_BYTES} bytes (MAX_MODEL_DATA_BYTES)"
                )
            data = json.loads(archive.read(info).decode("utf-8"))
    except LoadError:
        raise
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        raise LoadError(f"{path}: not an SB3 model file ({exc})") from None
    if not isinstance(data, dict):
        raise LoadError(f"{path}: not an SB3 model file (data is not a mapping)")
    return data


def _pickled_entries(data: dict[str, Any]) -> list[str]:
    """The keys SB3's ``json_to_data`` would unpickle (dicts with a ``:serialized:`` key)."""
    return sorted(k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v)


def model_run_id(path: str | Path) -> str | None:
    """The ``run_id`` stored in a model.zip (``None`` for a model saved without one)."""
    value = read_model_data(path).get("run_id")
    return value if isinstance(value, str) else None


def load_ppo(path: str | Path, venv: Any, overrides: dict[str, Any]) -> Any:
    """``PPO.load`` with every pickled entry of ``data`` replaced by ``overrides``.

    Args:
        path: The model.zip.
        venv: The env the model acts in.
        overrides: Replacement for each entry SB3 would unpickle, rebuilt from the run's
            validated config and env (see ``rx150_env.rl.training.model_overrides``).

    Raises:
        LoadError: a pickled entry without a replacement, or weights that do not fit.
    """
    from stable_baselines3 import PPO

    path = Path(path)
    data = read_model_data(path)
    unknown = [k for k in _pickled_entries(data) if k not in overrides]
    if unknown:
        raise LoadError(
            f"{path}: entries {unknown} of its data are pickles that rx150 does not know how to "
            "rebuild from the config; refusing to unpickle them"
        )
    try:
        return PPO.load(path, env=venv, device="cpu", custom_objects=dict(overrides))
    except pickle.UnpicklingError as exc:  # torch.load(weights_only=True) refused a payload
        raise LoadError(f"{path}: its weights are not plain tensors: {_first_line(exc)}") from None
    except (RuntimeError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise LoadError(f"{path}: the model does not fit its config: {_first_line(exc)}") from None


def _first_line(exc: BaseException) -> str:
    return (str(exc).strip().splitlines() or [type(exc).__name__])[0]


def stamp_model_zip(path: str | Path, run_id: str) -> None:
    """Write ``run_id`` into a model.zip's ``data`` (every other entry copied byte for byte)."""
    path = Path(path)
    data = read_model_data(path)
    data["run_id"] = run_id
    tmp = path.with_name(path.name + ".tmp")
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            payload = (
                json.dumps(data, indent=4).encode() if info.filename == "data" else src.read(info)
            )
            dst.writestr(info, payload)
    tmp.replace(path)


# --------------------------------------------------------------------------------------------
# one run, one id


def check_same_run(run_dir: str | Path, ids: dict[str, str | None]) -> str | None:
    """Refuse a folder whose files carry different run ids; returns the common id.

    ``ids`` maps a file name to the id it carries (``None``: it carries none). A run written
    before run ids existed carries none in any file and is accepted as it is.

    Raises:
        LoadError: naming the files and their ids.
    """
    values = set(ids.values())
    if len(values) <= 1:
        return next(iter(values), None)
    listing = ", ".join(f"{name}: {rid or 'none'}" for name, rid in ids.items())
    raise LoadError(
        f"{run_dir} mixes files of different runs (run ids {listing}); an interrupted or "
        "overwritten run? Train again with --overwrite, or --resume the run"
    )


def convert_legacy_run(run_dir: str | Path, trust_pickle: bool = False) -> list[Path]:
    """Rewrite a run saved with pickles in the safe format, once; returns the files written.

    ``vecnormalize.pkl`` (and each checkpoint's ``.pkl``) becomes ``.npz`` and is removed; every
    file gets one new run id (config.yaml, model.zip, eval.json, the statistics, checkpoints).

    Raises:
        LoadError: without ``trust_pickle``, or no legacy statistics to convert.
    """

    from rx150_env.yaml_io import load_yaml, write_json, write_yaml

    run = Path(run_dir)
    legacy = run / LEGACY_STATS_FILE
    if not legacy.is_file():
        raise LoadError(f"{run}: no {LEGACY_STATS_FILE} to convert")
    if not trust_pickle:
        raise LoadError(f"{legacy} is not converted: {PICKLE_WHY}")
    run_id = new_run_id()
    written: list[Path] = []
    pickles = [legacy, *sorted((run / "checkpoints").glob("model_vecnormalize_*_steps.pkl"))]
    for pkl in pickles:
        with pkl.open("rb") as f:
            vn = pickle.load(f)  # trusted by the caller: this is the one place that unpickles
        out = pkl.with_suffix(".npz")
        save_normalization(vn, out, run_id)
        pkl.unlink()
        written.append(out)
    models = [run / MODEL_FILE, *sorted((run / "checkpoints").glob("model_*_steps.zip"))]
    for model in models:
        if model.is_file():
            stamp_model_zip(model, run_id)
            written.append(model)
    cfg = load_yaml(run / CONFIG_FILE, "run config")
    if isinstance(cfg, dict):
        cfg = {k: v for k, v in cfg.items() if k != "run_id"}
        write_yaml(run / CONFIG_FILE, {**cfg, "run_id": run_id})
        written.append(run / CONFIG_FILE)
    for name in (EVAL_FILE, "evaluate.json"):
        path = run / name
        if path.is_file():
            summary = json.loads(path.read_text())
            summary["run_id"] = run_id
            write_json(path, summary)
            written.append(path)
    return written


def check_not_lerobot(run: str | Path) -> None:
    """Refuse a LeRobot policy folder (``model.safetensors``, no ``model.zip``) where an rx150
    run is expected, naming the two routes that do evaluate one.

    Raises:
        LoadError: ``run`` is a LeRobot policy folder.
    """
    run = Path(run)
    if not (run / MODEL_FILE).is_file() and (run / "model.safetensors").is_file():
        raise LoadError(
            f"{run} is a LeRobot policy, not an rx150 training run: evaluate it with "
            f"lerobot-eval --policy.path={run} --env.discover_packages_path=lerobot_env_rx150 "
            "--env.type=rx150 (docs/lerobot.md, 'The env plugin'), or record its episodes with "
            f"rx150 collect --policy lerobot:{run} (both in .venv-lerobot)"
        )
