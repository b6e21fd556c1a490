"""``rx150 sweep``: a grid of training runs over config fields and seeds, on Ray Tune.

Each trial is one ordinary ``training.train`` run (same validation, same run folder and files)
followed by the evaluation of ``rx150 evaluate`` (``comparison.evaluate_run``) on the
validation seeds (``rl.seeds``: the best run is a choice, so the test range stays unseen). Ray
Tune schedules the trials: on a local Ray instance (no dashboard, token authentication) by
default, or on a running cluster (``address``). A trial asks Ray for ``torch_threads`` CPUs and runs
torch and the batched physics on that many threads, so concurrent trials never oversubscribe
the cores.

The sweep folder (``out``)::

    sweep.json              the grid: base config, settings, seeds, trials (checked on resume)
    runs/<trial>/           one run folder per trial (``rx150 evaluate`` takes any of them)
    evaluate/<trial>/       its evaluate.json (validation seeds from VALIDATION_SEED_BASE)
    trials/<trial>.json     what came of the trial: status, figures, wall-clock, error
    table.md, table.json    mean +- spread over seeds per setting, every trial, the best run
    tune/                   Ray Tune's own experiment state

While training, a trial reports every evaluation (``train(on_evaluation=...)``) to Tune.
Trials are isolated: one that raises (a divergence's NaN, say) is recorded with its error and
the others go on. ``resume=True`` reruns only the trials without a complete outcome; an
interrupted run folder continues from its latest save (``training.train(resume=...)``).

The grid (``sweep_grid``: ``--set``, ``--seeds``, every trial's config) and the table
(``sweep_table``) have modules of their own; this one runs the trials. Their public names are
importable from here too.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import socket
import sys
import time
from pathlib import Path
from typing import Any

from rx150_env.errors import ConfigError, LoadError, RX150Error, check_number
from rx150_env.registration import TASKS, env_entry
from rx150_env.rl.seeds import VALIDATION_SEED_BASE
from rx150_env.rl.sweep_grid import (
    MAX_TRIALS,
    OWNER,
    PATH_KWARGS,
    SweepSpec,
    build_spec,
    parse_seeds,
    parse_set,
    resolve_inputs,
)
from rx150_env.rl.sweep_table import (
    FAILED,
    MAX_SPEC_BYTES,
    SPEC_FILE,
    UNFINISHED,
    primary_figure,
    rank_key,
    read_json_object,
    sweep_table,
    table_markdown,
    trial_outcome,
)
from rx150_env.yaml_io import (
    OUTPUT_MARKER,
    check_replaceable,
    output_owner,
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
    "table_markdown",
    "rank_key",
    "resolve_inputs",
    "trial_outcome",
    "MAX_TRIALS",
    "MAX_SPEC_BYTES",
    "PATH_KWARGS",
    "SPEC_FILE",
    "UNFINISHED",
]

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


def _is_complete_run(run: Path) -> bool:
    path = run / "eval.json"
    if not path.is_file():
        return False
    try:
        return read_json_object(path, "eval.json").get("status") == "complete"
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
    spec = read_json_object(sweep / SPEC_FILE, "sweep spec")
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
            # The best run is a choice: made on validation seeds, so that the test range
            # (``rx150 evaluate RUN`` afterwards) stays unseen.
            seed=VALIDATION_SEED_BASE,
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
        train_summary = read_json_object(run / "eval.json", "eval.json")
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
        _writetrial_outcome(sweep, name, outcome)
        raise
    outcome["wall_s"] = round(time.perf_counter() - start, 2)
    _writetrial_outcome(sweep, name, outcome)
    tune.report({"phase": "final", figure: figures[figure], "wall_s": outcome["wall_s"]})


def _writetrial_outcome(sweep: Path, name: str, outcome: dict[str, Any]) -> None:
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
        old = read_json_object(out / SPEC_FILE, "sweep spec")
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
        todo = [t for t in spec.trials if (trial_outcome(out, t) or {}).get("status") != "complete"]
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
        if name in spec.trials and result.error is not None and trial_outcome(out, name) is None:
            # The worker died without writing its outcome (a crash, a lost node).
            text = " ".join(str(result.error).split())[:500]
            _writetrial_outcome(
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
