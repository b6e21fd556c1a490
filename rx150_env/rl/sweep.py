"""``rx150 sweep``: a grid of training runs over config fields and seeds, on Ray Tune.

Each trial is one ordinary ``training.train`` run (same validation, same run folder and files)
followed by the held-out evaluation of ``rx150 evaluate`` (``comparison.evaluate_run``). Ray
Tune schedules the trials: on a local Ray instance (no dashboard, token authentication) by
default, or on a running cluster (``address``). A trial asks Ray for ``torch_threads`` CPUs and runs
torch and the batched physics on that many threads, so concurrent trials never oversubscribe
the cores.

The sweep folder (``out``)::

    sweep.json              the grid: base config, settings, seeds, trials (checked on resume)
    runs/<trial>/           one run folder per trial (``rx150 evaluate`` takes any of them)
    evaluate/<trial>/       its evaluate.json (held-out seeds from TEST_SEED_BASE)
    trials/<trial>.json     what came of the trial: status, figures, wall-clock, error
    table.md, table.json    mean +- spread over seeds per setting, every trial, the best run
    tune/                   Ray Tune's own experiment state

While training, a trial reports every evaluation (``train(on_evaluation=...)``) to Tune.
Trials are isolated: one that raises (a divergence's NaN, say) is recorded with its error and
the others go on. ``resume=True`` reruns only the trials without a complete outcome; an
interrupted run folder continues from its latest save (``training.train(resume=...)``).
"""

from __future__ import annotations

import contextlib
import copy
import itertools
import json
import math
import os
import shutil
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rx150_env.errors import ConfigError, LoadError, RX150Error, check_number
from rx150_env.registration import TASKS, env_entry
from rx150_env.yaml_io import (
    OUTPUT_MARKER,
    check_replaceable,
    output_owner,
    parse_yaml,
    read_text,
    to_json,
    write_atomic,
    write_json,
)

__all__ = [
    "OWNER",
    "SweepSpec",
    "SweepInterrupted",
    "FAILED",
    "RAY_CONNECT_TIMEOUT_S",
    "parse_set",
    "parse_seeds",
    "build_spec",
    "run_sweep",
    "require_ray",
    "sweep_table",
    "primary_figure",
]

OWNER = "rx150 sweep"
SPEC_FILE = "sweep.json"
#: Most trials one sweep may hold (settings x seeds).
MAX_TRIALS = 1000
#: Largest sweep.json / trial outcome read back (bytes).
MAX_SPEC_BYTES = 4 * 1024 * 1024


#: Table statuses of trials that a ``--resume`` runs (again).
UNFINISHED = ("interrupted", "not run")
#: Table statuses of trials that failed: the sweep exits non-zero and names them.
FAILED = ("error", "diverged")
#: Seconds to wait for a ``--address`` to answer before refusing it.
RAY_CONNECT_TIMEOUT_S = 10.0


class SweepInterrupted(RX150Error):
    """The sweep stopped (Ctrl-C) with trials unfinished; the table of what finished is written.

    Attributes:
        out: The sweep folder.
        trials: The unfinished trials.
    """

    exit_code = 130

    def __init__(self, out: Path, trials: list[str]) -> None:
        self.out, self.trials = out, trials
        super().__init__(
            f"interrupted with {len(trials)} trial(s) unfinished; the table of the others is in "
            f"{out / 'table.md'}; continue with the same command and --resume"
        )


@dataclass(frozen=True)
class SweepSpec:
    """A validated grid.

    Attributes:
        config: The base training config, resolved (``training.validate_config``).
        grid: Dotted config key -> the values it takes, in command-line order.
        seeds: Training seeds run for every setting.
        episodes: Held-out episodes of each trial's final evaluation.
        trials: Trial name -> ``{"setting": i, "seed": s, "config": resolved config}``.
        settings: One ``{key: value}`` per grid point.
    """

    config: dict[str, Any]
    grid: dict[str, list[Any]]
    seeds: list[int]
    episodes: int
    trials: dict[str, dict[str, Any]]
    settings: list[dict[str, Any]]

    def to_json(self) -> dict[str, Any]:
        """What ``sweep.json`` holds (everything a resumed sweep must find unchanged)."""
        return {
            "written_by": OWNER,
            "config": self.config,
            "grid": self.grid,
            "seeds": self.seeds,
            "episodes": self.episodes,
            "settings": self.settings,
            "trials": self.trials,
        }


def _split_values(text: str) -> list[str]:
    """``"1,2,[3,4]"`` -> ``["1", "2", "[3,4]"]``: commas inside brackets stay."""
    out, depth, cur = [], 0, ""
    for ch in text:
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        if ch == "," and depth == 0:
            out.append(cur)
            cur = ""
        else:
            cur += ch
    out.append(cur)
    return out


def parse_set(item: str) -> tuple[str, list[Any]]:
    """``"ppo.learning_rate=1e-4,3e-4"`` -> ``("ppo.learning_rate", [0.0001, 0.0003])``.

    Each value is read as YAML (numbers, ``true``, ``null``, ``[256, 256]``).

    Raises:
        ConfigError: no ``=``, an empty key or value, or a value that is not YAML.
    """
    key, sep, values = item.partition("=")
    key = key.strip()
    if not sep or not key or not values.strip():
        raise ConfigError(
            f"--set {item!r}: expected KEY=V1,V2,... (e.g. ppo.learning_rate=1e-4,3e-4)"
        )
    parsed = []
    for text in _split_values(values):
        if not text.strip():
            raise ConfigError(f"--set {item!r}: an empty value")
        try:
            parsed.append(parse_yaml(text, f"--set {key}"))
        except LoadError as exc:
            raise ConfigError(f"--set {item!r}: {exc}") from None
    return key, parsed


def parse_seeds(text: str) -> list[int]:
    """``"0,1,2"`` -> ``[0, 1, 2]`` (each a training seed, 0-999, no repeats)."""
    try:
        seeds = [int(s) for s in text.split(",")]
    except ValueError:
        raise ConfigError(
            f"--seeds {text!r}: expected comma-separated integers, e.g. 0,1,2"
        ) from None
    for s in seeds:
        check_number(s, "--seeds", 0, 999, integer=True)
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"--seeds {text!r}: a seed is repeated")
    return seeds


def _set_dotted(cfg: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    node = cfg
    for i, part in enumerate(parts[:-1]):
        child = node.get(part)
        if not isinstance(child, dict):
            where = ".".join(parts[: i + 1])
            raise ConfigError(f"--set {key}: config field '{where}' is not a mapping")
        node = child
    node[parts[-1]] = copy.deepcopy(value)


def build_spec(
    config: dict[str, Any],
    grid: dict[str, list[Any]],
    seeds: list[int],
    episodes: int = 64,
) -> SweepSpec:
    """Validate every trial's config before anything runs; name the trials.

    Trial ``<name>_s<i>_seed<s>`` is setting ``i`` of the grid (the product of the values in
    key order) with training seed ``s``.

    Raises:
        ConfigError: a bad key or value (naming the field, via ``validate_config``), a key
            that is also ``seed`` or ``name``, no seeds, or more than ``MAX_TRIALS`` trials.
    """
    from rx150_env.rl.training import validate_config

    base = resolve_inputs(validate_config(config))
    for key in grid:
        if key in ("seed", "name"):
            raise ConfigError(f"--set {key}: the sweep sets '{key}' itself (use --seeds)")
        if not grid[key]:
            raise ConfigError(f"--set {key}: no values")
    if not seeds:
        raise ConfigError("--seeds: at least one seed")
    check_number(episodes, "--episodes", 1, 100_000, integer=True)
    keys = list(grid)
    points = [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*grid.values())]
    if len(points) * len(seeds) > MAX_TRIALS:
        raise ConfigError(
            f"{len(points)} settings x {len(seeds)} seeds = {len(points) * len(seeds)} trials; "
            f"the limit is {MAX_TRIALS}"
        )
    trials: dict[str, dict[str, Any]] = {}
    for i, point in enumerate(points):
        for seed in seeds:
            cfg = copy.deepcopy(base)
            for key, value in point.items():
                _set_dotted(cfg, key, value)
            cfg["seed"] = seed
            cfg["name"] = f"{base['name']}_s{i}_seed{seed}"
            try:
                cfg = validate_config(cfg)
            except ConfigError as exc:
                raise ConfigError(f"setting {point}: {exc}") from None
            trials[cfg["name"]] = {"setting": i, "seed": seed, "config": cfg}
    # Round-trip through JSON so a spec compares equal to the one read back from sweep.json.
    spec = json.loads(to_json({"config": base, "grid": grid, "settings": points, "trials": trials}))
    return SweepSpec(
        spec["config"], spec["grid"], list(seeds), int(episodes), spec["trials"], spec["settings"]
    )


#: env keywords that may name a file of their own (besides ``training.FILE_KWARGS``, embedded).
PATH_KWARGS = ("mission", "xml_file", "scene")


def resolve_inputs(cfg: dict[str, Any]) -> dict[str, Any]:
    """``cfg`` with every input file its ``env_kwargs`` name read or made absolute here.

    A trial runs in a Ray worker, whose working folder is not this one (and on a cluster not
    even this machine's): the recipe and parameter files are embedded (``training.embed_inputs``),
    and a relative mission, model or scene file becomes an absolute path, checked to exist.

    Raises:
        LoadError: a named file that cannot be read.
    """
    from rx150_env.rl.training import embed_inputs

    cfg = embed_inputs(cfg)
    kwargs = dict(cfg["env_kwargs"])
    for key in PATH_KWARGS:
        value = kwargs.get(key)
        if not isinstance(value, str) or not value.endswith((".yaml", ".yml", ".xml")):
            continue  # a built-in name ("seed", "scene"), not a file
        path = Path(value).expanduser()
        if not path.is_file():
            raise LoadError(
                f"config field 'env_kwargs.{key}': no file {value!r} (from {Path.cwd()})"
            )
        kwargs[key] = str(path.resolve())
    return {**cfg, "env_kwargs": kwargs}


def primary_figure(env_id: str) -> tuple[str, str]:
    """The figure a sweep ranks by and its direction: the task's first ``rx150 evaluate``
    figure (Reach: ``success_rate``, ``max``; Waypoints: ``rms_error_m``, ``min``)."""
    name = TASKS[env_entry(env_id).task][0]
    return name, "min" if name.endswith("_m") else "max"


def _rank(figures: dict[str, Any], names: tuple[str, ...]) -> tuple[float, ...]:
    """A trial's rank key: its figures in the task's order, each signed so that larger is
    better (distances and errors count down), so that ties on the first figure (every trial at
    0 % success, say) go to the next; the lag, often undefined, is left out."""
    key = []
    for name in names:
        if name == "lag_s":
            continue
        value = figures.get(name)
        value = float(value) if isinstance(value, (int, float)) else math.nan
        value = -math.inf if not math.isfinite(value) else value
        key.append(-value if name.endswith("_m") and math.isfinite(value) else value)
    return tuple(key)


def _read_json(path: Path, what: str) -> dict[str, Any]:
    try:
        data = json.loads(read_text(path, what, MAX_SPEC_BYTES))
    except ValueError as exc:
        raise LoadError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise LoadError(f"{path}: not a JSON object")
    return data


def _outcome(sweep: Path, trial: str) -> dict[str, Any] | None:
    path = sweep / "trials" / f"{trial}.json"
    return _read_json(path, "trial outcome") if path.is_file() else None


def _is_complete_run(run: Path) -> bool:
    path = run / "eval.json"
    if not path.is_file():
        return False
    try:
        return _read_json(path, "eval.json").get("status") == "complete"
    except LoadError:
        return False


def _train_or_continue(cfg: dict[str, Any], runs: Path, report: Any) -> Path:
    """The trial's run folder, trained to completion: a complete one is kept, an interrupted
    one continues from its latest save, anything else (nothing saved) starts again."""
    from rx150_env.rl import training

    threads = cfg["torch_threads"]  # the CPUs the trial asked Ray for: torch and physics
    run = runs / cfg["name"]
    if _is_complete_run(run):
        return run
    if (run / "config.yaml").is_file():
        try:
            return training.train(
                resume=run, progress_bar=False, on_evaluation=report, physics_threads=threads
            )
        except LoadError as exc:
            if "no model.zip or checkpoint" not in str(exc):
                raise
    return training.train(
        cfg,
        runs,
        progress_bar=False,
        overwrite=True,
        on_evaluation=report,
        physics_threads=threads,
    )


def _trial(params: dict[str, Any]) -> None:
    """One trial, inside a Ray worker: train, evaluate, write ``trials/<trial>.json``.

    A failure is written down first and then raised again, so that Tune records the trial as
    errored too (and a crash that writes nothing is still caught by the driver).
    """
    import torch
    from ray import tune

    from rx150_env.rl.comparison import evaluate_run

    sweep, name = Path(params["sweep_dir"]), params["trial"]
    spec = _read_json(sweep / SPEC_FILE, "sweep spec")
    trial = spec["trials"][name]
    cfg = trial["config"]
    figure, _ = primary_figure(cfg["env_id"])
    torch.set_num_threads(cfg["torch_threads"])
    start = time.perf_counter()
    outcome: dict[str, Any] = {
        "trial": name,
        "setting": trial["setting"],
        "seed": trial["seed"],
        "run": f"runs/{name}",
        "node": os.uname().nodename,
    }

    def report(metrics: dict[str, Any]) -> None:
        tune.report({**metrics, "phase": "train"})

    try:
        run = _train_or_continue(cfg, sweep / "runs", report)
        result = evaluate_run(
            run,
            episodes=spec["episodes"],
            out=sweep / "evaluate" / name,
            progress=False,
            overwrite=True,
        )
        rows = result["results"]
        figures = rows["ppo/random" if "ppo/random" in rows else "ppo"]
        figures = {k: figures.get(k) for k in TASKS[env_entry(cfg["env_id"]).task]}
        # A non-finite figure is a diverged policy; the lag is undefined whenever a policy
        # does not track (missions.scoring), which is no divergence.
        finite = all(
            isinstance(v, (int, float)) and math.isfinite(v)
            for k, v in figures.items()
            if k != "lag_s"
        )
        train_summary = _read_json(run / "eval.json", "eval.json")
        outcome.update(
            status="complete" if finite else "diverged",
            figures=figures,
            train_wall_s=train_summary.get("wall_time_s"),
            timesteps=train_summary.get("total_timesteps"),
        )
    except Exception as exc:
        text = " ".join(str(exc).split())[:500]
        outcome.update(
            status="diverged" if "nan" in text.lower() else "error",
            error=f"{type(exc).__name__}: {text}",
        )
        outcome["wall_s"] = round(time.perf_counter() - start, 2)
        _write_outcome(sweep, name, outcome)
        raise
    outcome["wall_s"] = round(time.perf_counter() - start, 2)
    _write_outcome(sweep, name, outcome)
    tune.report({"phase": "final", figure: figures[figure], "wall_s": outcome["wall_s"]})


def _write_outcome(sweep: Path, name: str, outcome: dict[str, Any]) -> None:
    (sweep / "trials").mkdir(exist_ok=True)
    write_json(sweep / "trials" / f"{name}.json", outcome)


def _prepare(out: Path, spec: SweepSpec, resume: bool, overwrite: bool) -> None:
    """A new sweep gets an empty (or its own earlier, with ``overwrite``) folder; a resumed
    one must hold this very grid."""
    if resume:
        if overwrite:
            raise ConfigError("--resume continues a sweep; --overwrite replaces one: not both")
        if output_owner(out) != OWNER or not (out / SPEC_FILE).is_file():
            raise ConfigError(f"--resume: {str(out)!r} is not a sweep folder ({SPEC_FILE} missing)")
        old = _read_json(out / SPEC_FILE, "sweep spec")
        new = spec.to_json()
        diff = sorted(k for k in new if old.get(k) != new[k])
        if diff:
            raise ConfigError(
                f"--resume: {out / SPEC_FILE} was written for another sweep (differs in "
                f"{', '.join(diff)}); give the same CONFIG, --set, --seeds and --episodes"
            )
        return
    if check_replaceable(out, OWNER, flag="--out", overwrite=overwrite):
        shutil.rmtree(out)
    _make_folder(out)
    # The marker first: a sweep interrupted at any point is recognised as one by --resume.
    write_json(out / OUTPUT_MARKER, {"written_by": OWNER})
    write_json(out / SPEC_FILE, spec.to_json())


def _make_folder(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(
            f"--out {str(out)!r}: cannot make the sweep folder there ({exc.strerror or exc})"
        ) from None


def _check_writable(out: Path, spec: SweepSpec, resume: bool, overwrite: bool) -> None:
    """What ``_prepare`` would refuse, refused before Ray starts and before anything is deleted."""
    if resume:
        _prepare(out, spec, resume, overwrite)  # for a resume it only reads and checks
        return
    check_replaceable(out, OWNER, flag="--out", overwrite=overwrite)
    parent = next((p for p in out.parents if p.exists()), None)
    if (
        parent is not None
        and not out.exists()
        and not (parent.is_dir() and os.access(parent, os.W_OK))
    ):
        raise ConfigError(
            f"--out {str(out)!r}: cannot make the sweep folder there ({parent} is not a "
            "writable folder)"
        )


def check_address(address: str, timeout_s: float = RAY_CONNECT_TIMEOUT_S) -> None:
    """Refuse a ``--address`` where nothing answers within ``timeout_s`` (Ray would wait on).

    ``HOST:PORT`` and ``ray://HOST:PORT`` are tried with a plain TCP connection; ``auto`` (Ray's
    own discovery) is left to Ray.

    Raises:
        ConfigError: not ``HOST:PORT``, or nothing listening there.
    """
    if address == "auto":
        return
    text = address.removeprefix("ray://")
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError(f"--address {address!r}: expected HOST:PORT (or ray://HOST:PORT)")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s):
            pass
    except OSError as exc:
        why = "no answer" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise ConfigError(
            f"--address {address}: no Ray cluster answers there within {timeout_s:g} s ({why}); "
            "start it with `ray start --head`, or leave --address out for a local Ray"
        ) from None


def _check_schedulable(spec: SweepSpec, cpus: float, where: str) -> None:
    need = max(t["config"]["torch_threads"] for t in spec.trials.values())
    if need > cpus:
        raise ConfigError(
            f"config field 'torch_threads': each trial asks Ray for {need} CPUs and {where} has "
            f"{cpus:g}, so no trial could ever start; lower torch_threads to at most {int(cpus)}"
        )


def require_ray() -> None:
    """Raises ConfigError (with the install line) when Ray Tune is not installed."""
    try:
        import ray.tune  # noqa: F401
    except ImportError as exc:
        raise ConfigError(
            f"this needs Ray Tune, the ray extra: pip install -e '.[ray]' ({exc})"
        ) from None


def init_ray(address: str | None, num_cpus: int | None) -> bool:
    """Connect to ``address`` or start a local Ray; True if this call started it.

    The local instance has no dashboard, requires Ray's token authentication (Ray's default
    for a new local cluster; the token in ``~/.ray/auth_token``) and reports no usage
    statistics. Ray 2.60 refuses a loopback node address (it replaces 127.0.0.1 with the
    machine's own) and its gRPC servers listen on every interface: the token is what keeps
    other machines out.
    """
    import ray

    if ray.is_initialized():
        return False
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    if address is not None:
        try:
            ray.init(address=address, log_to_driver=False)
        except ConnectionError as exc:
            raise ConfigError(
                f"--address {address}: {exc}. A cluster with token authentication (Ray 2.60's "
                "default) needs RAY_AUTH_MODE=token in this shell's environment and the "
                "cluster's token in ~/.ray/auth_token or RAY_AUTH_TOKEN"
            ) from None
    else:
        # A new local cluster has token authentication on by default in Ray 2.60 (unless
        # RAY_AUTH_MODE=disabled); setting it here would leave this process's cached config
        # without it, and the driver could not reach its own cluster.
        ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
    return True


def run_sweep(
    config: dict[str, Any],
    grid: dict[str, list[Any]],
    seeds: list[int],
    out: str | Path,
    *,
    episodes: int = 64,
    address: str | None = None,
    max_concurrent: int | None = None,
    num_cpus: int | None = None,
    resume: bool = False,
    overwrite: bool = False,
) -> dict[str, Any]:
    """Run (or resume) a sweep and write its table; returns ``table.json``'s content.

    Args:
        config: The base training config (``training.load_config``).
        grid: Dotted key -> values (``parse_set``).
        seeds: Training seeds, each run for every setting.
        out: The sweep folder (module docstring).
        episodes: Held-out episodes of each trial's final evaluation.
        address: A running Ray cluster (``ray://...`` or ``HOST:PORT``); None starts a local
            Ray (``init_ray``).
        max_concurrent: Most trials at once (default: as many as the CPUs allow).
        num_cpus: CPUs of the local Ray (default: all); ignored with ``address``.
        resume: Continue the sweep in ``out`` (same grid), rerunning nothing complete.
        overwrite: Replace an earlier sweep in ``out``.

    Raises:
        ConfigError: a bad grid (before anything runs), ``out`` not replaceable, or a resumed
            sweep whose grid differs.
    """
    if max_concurrent is not None:
        check_number(max_concurrent, "--max-concurrent", 1, 10_000, integer=True)
    if num_cpus is not None:
        check_number(num_cpus, "--num-cpus", 1, 10_000, integer=True)
    spec = build_spec(config, grid, seeds, episodes)
    require_ray()
    shown = Path(out)  # as the user gave it, for the printed commands
    out = shown.resolve()
    # Everything that can be refused is refused before an earlier sweep is replaced.
    _check_writable(out, spec, resume, overwrite)
    if address is not None:
        check_address(address)
    elif num_cpus is not None:
        _check_schedulable(spec, num_cpus, "the local Ray (--num-cpus)")
    import ray

    started = init_ray(address, num_cpus)
    try:
        where = "the local Ray" if address is None else f"the cluster at {address}"
        _check_schedulable(spec, float(ray.cluster_resources().get("CPU", 0.0)), where)
        _prepare(out, spec, resume, overwrite)
        todo = [t for t in spec.trials if (_outcome(out, t) or {}).get("status") != "complete"]
        skipped = len(spec.trials) - len(todo)
        if todo:
            _run_trials(out, spec, todo, max_concurrent)
    finally:
        if started:
            ray.shutdown()
    table = sweep_table(out, shown=shown)
    table["resumed"] = {"skipped_complete": skipped, "ran": len(todo)} if resume else None
    write_json(out / "table.json", table)
    write_atomic(out / "table.md", table_markdown(table))
    unfinished = [r["trial"] for r in table["trials"] if r["status"] in UNFINISHED]
    if unfinished:
        raise SweepInterrupted(shown, unfinished)
    return table


def _run_trials(out: Path, spec: SweepSpec, todo: list[str], max_concurrent: int | None) -> None:
    """Run ``todo`` on the Ray this process is connected to (``init_ray``)."""
    from ray import tune

    cpus = max(t["config"]["torch_threads"] for t in spec.trials.values())
    tune_dir = out / "tune"
    tune_dir.mkdir(exist_ok=True)
    run_name = f"run{sum(1 for _ in tune_dir.iterdir())}"
    tuner = tune.Tuner(
        tune.with_resources(_trial, {"cpu": cpus}),
        param_space={"trial": tune.grid_search(todo), "sweep_dir": str(out)},
        tune_config=tune.TuneConfig(max_concurrent_trials=max_concurrent),
        run_config=tune.RunConfig(
            name=run_name,
            storage_path=str(tune_dir),
            failure_config=tune.FailureConfig(max_failures=0),
            verbose=0,
        ),
    )
    # Tune prints its banner to stdout even at verbose=0: keep stdout for the table/JSON.
    with contextlib.redirect_stdout(sys.stderr):
        results = tuner.fit()
    for result in results:
        # A trial stopped before it reported anything has no config here: it stays
        # without an outcome, and the table calls it interrupted.
        name = (result.config or {}).get("trial")
        if name in spec.trials and result.error is not None and _outcome(out, name) is None:
            # The worker died without writing its outcome (a crash, a lost node).
            text = " ".join(str(result.error).split())[:500]
            _write_outcome(
                out,
                name,
                {
                    "trial": name,
                    "setting": spec.trials[name]["setting"],
                    "seed": spec.trials[name]["seed"],
                    "run": f"runs/{name}",
                    "status": "error",
                    "error": f"{type(result.error).__name__}: {text}",
                },
            )


def _spread(values: list[float]) -> dict[str, Any]:
    if not values:
        return {"mean": None, "sd": None, "min": None, "max": None}
    a = np.asarray(values, dtype=float)
    return {
        "mean": float(a.mean()),
        "sd": float(a.std(ddof=1)) if a.size > 1 else 0.0,
        "min": float(a.min()),
        "max": float(a.max()),
    }


def sweep_table(out: str | Path, shown: str | Path | None = None) -> dict[str, Any]:
    """The table of the sweep in ``out`` from its trial outcomes: per setting the primary
    figure's mean, sample standard deviation and range over the complete seeds and the mean
    wall-clock per trial; every trial's row; the best complete run (by the task's figures in
    order, ``_rank``; its folder relative to ``out``; the ``rx150 evaluate`` command with
    ``shown``, default ``out``, in front)."""
    out = Path(out)
    shown = out if shown is None else Path(shown)
    spec = _read_json(out / SPEC_FILE, "sweep spec")
    env_id = spec["config"]["env_id"]
    figure, mode = primary_figure(env_id)
    names = TASKS[env_entry(env_id).task]
    rows = []
    for name, trial in spec["trials"].items():
        # No outcome: stopped while it ran (its run folder begun), or never started.
        started = (out / "runs" / name / "config.yaml").is_file()
        o = _outcome(out, name) or {"status": "interrupted" if started else "not run"}
        rows.append(
            {
                "trial": name,
                "setting": trial["setting"],
                "seed": trial["seed"],
                "status": o.get("status"),
                "figures": o.get("figures"),
                "wall_s": o.get("wall_s"),
                "train_wall_s": o.get("train_wall_s"),
                "run": o.get("run", f"runs/{name}"),
                "error": o.get("error"),
            }
        )
    settings = []
    for i, point in enumerate(spec["settings"]):
        mine = [r for r in rows if r["setting"] == i]
        done = [r for r in mine if r["status"] == "complete"]
        settings.append(
            {
                "setting": i,
                "values": point,
                "trials": len(mine),
                "complete": len(done),
                "figures": {k: _spread([r["figures"][k] for r in done]) for k in names},
                "wall_s": _spread([r["wall_s"] for r in mine if r["wall_s"] is not None]),
            }
        )
    done = [r for r in rows if r["status"] == "complete"]
    best = None
    if done:
        b = max(done, key=lambda r: _rank(r["figures"], names) + (-r["seed"],))
        best = {
            "trial": b["trial"],
            "run": b["run"],
            figure: b["figures"][figure],
            "evaluate": f"rx150 evaluate {shown / b['run']}",
        }
    return {
        "env_id": env_id,
        "figure": figure,
        "mode": mode,
        "failed": [r["trial"] for r in rows if r["status"] in FAILED],
        "episodes": spec["episodes"],
        "grid": spec["grid"],
        "seeds": spec["seeds"],
        "settings": settings,
        "trials": rows,
        "best": best,
    }


def _fmt(value: Any, figure: str) -> str:
    if value is None:
        return "-"
    if figure.endswith("_rate") or figure.endswith("_fraction"):
        return f"{100 * value:.1f} %"
    if figure.endswith("_m"):
        return f"{1000 * value:.2f} mm"
    return f"{value:.3g}"


def _pm(spread: dict[str, Any], figure: str) -> str:
    if spread["mean"] is None:
        return "-"
    return f"{_fmt(spread['mean'], figure)} ± {_fmt(spread['sd'], figure)}"


def table_markdown(table: dict[str, Any]) -> str:
    """``table.json`` as Markdown: settings (mean +- sd over seeds, range), then trials."""
    fig = table["figure"]
    names = list(table["settings"][0]["figures"]) if table["settings"] else [fig]
    extra = next((n for n in names if n != fig and n.startswith("mean_")), None)
    keys = list(table["grid"])
    lines = [
        f"# Sweep: {table['env_id']}, {len(table['seeds'])} seeds per setting",
        "",
        f"Figure: `{fig}` ({table['mode']} is best) of `rx150 evaluate` on "
        f"{table['episodes']} held-out episodes per trial; mean ± sample SD over the complete "
        "seeds, and their range.",
        "",
        "| setting |"
        + "".join(f" `{k}` |" for k in keys)
        + f" complete | {fig} mean ± sd | range |"
        + (f" {extra} mean ± sd |" if extra else "")
        + " wall s / trial |",
        "|---|" + "---|" * len(keys) + "---|---|---|" + ("---|" if extra else "") + "---|",
    ]
    for s in table["settings"]:
        f = s["figures"][fig]
        sd = "-" if f["sd"] is None else _fmt(f["sd"], fig)
        rng = "-" if f["min"] is None else f"{_fmt(f['min'], fig)} - {_fmt(f['max'], fig)}"
        wall = "-" if s["wall_s"]["mean"] is None else f"{s['wall_s']['mean']:.0f}"
        lines.append(
            f"| {s['setting']} |"
            + "".join(f" {s['values'][k]} |" for k in keys)
            + f" {s['complete']}/{s['trials']} | {_fmt(f['mean'], fig)} ± {sd} | {rng} |"
            + (f" {_pm(s['figures'][extra], extra)} |" if extra else "")
            + f" {wall} |"
        )
    lines += [
        "",
        f"| trial | seed | status | {fig} |"
        + (f" {extra} |" if extra else "")
        + " wall s | note |",
        "|---|---|---|---|" + ("---|" if extra else "") + "---|---|",
    ]
    for r in table["trials"]:
        figs = r["figures"] or {}
        wall = "-" if r["wall_s"] is None else f"{r['wall_s']:.0f}"
        note = (r["error"] or "").replace("|", "/")[:160]
        lines.append(
            f"| {r['trial']} | {r['seed']} | {r['status']} | {_fmt(figs.get(fig), fig)} |"
            + (f" {_fmt(figs.get(extra), extra)} |" if extra else "")
            + f" {wall} | {note} |"
        )
    failed = table.get("failed") or []
    if failed:
        lines += [
            "",
            f"**{len(failed)} trial(s) failed** (the note says why): {', '.join(failed)}.",
        ]
    if table["best"] is not None:
        lines += ["", f"Best run: `{table['best']['run']}`: `{table['best']['evaluate']}`."]
    return "\n".join(lines) + "\n"
