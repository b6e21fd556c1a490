"""System identification: fit the servo and joint parameters to logged motion.

Minimises the simulated-minus-logged joint angles, over every sample of every fit log (each
log weighted by its number of samples, so logs count equally), with
``mujoco.minimize.least_squares`` (MuJoCo's bounded Levenberg-Marquardt; the Jacobian by
finite differences, every column a simulation of the whole log, all of them in one threaded
``mujoco.rollout`` call). Parameters (``ModelParams``): per arm joint servo ``kp`` and ``kv``,
joint ``damping``, ``frictionloss`` and ``armature``, and one command ``delay``; each has box
bounds and is optimised in the unit interval of its bounds.

The servo damping ``kv`` and the joint ``damping`` act alike (both oppose joint velocity) until
the servo saturates, so a log determines their sum well and the split between them only
through the force-limited moments: compare ``kv + damping`` when reading a fit.

Efforts: where a log has them (``JointLog.effort``, the current-sensing XM430-W350 joints), the
simulated efforts are fitted too, each effort error counted as the angle error a nominal servo
would need to make that torque (``torque / kp``). From joint angles alone the arm's motion is
unchanged when its masses, servo gains, damping, friction and rotor inertia all scale together:
``gravity`` (a mass scale) is identified only with efforts, and ``torque_scale`` (the current to
torque constant) only against a known mass: it is held unless asked for.

What a log cannot tell (``FitResult.identifiability``): before the fit, the Jacobian at the start
ranks the parameters by how much the logs say about each given the ones ranked before it
(pivoted QR, parameters in units of their bound span); one whose conditional resolution (the
change that moves the fit's RMS error by ``NOISE_FLOOR_DEG``, one encoder step's RMS) is over a
half of its prior spread is held at its prior and named, with the excitation that would
identify it. After the fit, every fitted parameter carries a 1-sigma uncertainty from the fit's
curvature (the change, the others re-fitted, that moves the RMS error by the larger of the
floor and the fit's remaining misfit).
"""

from __future__ import annotations

import io
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from mujoco import minimize
from numpy.typing import NDArray

from rx150_env.arm.kinematics import ARM_JOINT_NAMES
from rx150_env.errors import ConfigError, check_number
from rx150_env.logs import JointLog
from rx150_env.sim.model import load_model
from rx150_env.sim.motors import CURRENT_SENSING, MOTOR_MODELS
from rx150_env.sim.params import (
    DEFAULT_BOUNDS,
    PER_JOINT,
    PRIORS,
    ModelParams,
    is_params_file,
)
from rx150_env.twin.replay import (
    DEFAULT_ACCEL_TIME,
    DEFAULT_MOVING_TIME,
    ReplayPlan,
    ReplayResult,
    simulate,
)
from rx150_env.yaml_io import write_atomic

__all__ = [
    "FIT_GROUPS",
    "DEFAULT_FIT",
    "NOISE_FLOOR_DEG",
    "EFFORT_FLOOR_MA",
    "EXCITATION",
    "FitResult",
    "check_outputs",
    "default_bounds",
    "identify",
    "replay_error",
]

#: Parameter groups that can be fitted (the rest stay at their initial values).
FIT_GROUPS = (*PER_JOINT, "delay", "gravity", "payload", "torque_scale")
#: What is fitted unless asked otherwise: all but the torque constants (which trade against
#: gravity in a log's efforts; identify them against a known payload).
DEFAULT_FIT = (*PER_JOINT, "delay", "gravity", "payload")
#: The RMS joint error (deg) a fit cannot tell from noise: one encoder step (0.088 deg) RMS.
NOISE_FLOOR_DEG = 0.088 / math.sqrt(12.0)
#: The RMS effort error (mA) a fit cannot tell from noise: one Present_Current step (2.69 mA)
#: RMS, doubled for the current's ripple.
EFFORT_FLOOR_MA = 2.0 * 2.69 / math.sqrt(12.0)
#: Per group: the excitation that identifies it (named when a log does not).
EXCITATION = {
    "kp": "steps and chirps of that joint (rx150 excite), or held poses with efforts",
    "kv": "fast moves of that joint (rx150 excite with a shorter --moving-time)",
    "damping": "moves fast enough to saturate the servo (kv and damping split only there)",
    "frictionloss": "slow approaches to held poses from both directions (rx150 excite --static)",
    "armature": "fast reversals of that joint (rx150 excite chirps, a shorter --moving-time)",
    "delay": "sharp goal changes (rx150 excite)",
    "gravity": "held poses across the range with efforts recorded (rx150 excite --static)",
    "payload": "held poses with the wrist pitched across its range, efforts recorded "
    "(rx150 excite --static)",
    "torque_scale": "a static sweep with a known mass in the gripper, efforts recorded "
    "(rx150 excite --static, once with and once without it)",
}
_N = len(ARM_JOINT_NAMES)
# Residuals are in noise units: joint errors over NOISE_FLOOR_DEG, effort errors over
# EFFORT_FLOOR_MA, so one unit of either is what the sensors can just tell.
_ANGLE_UNIT = math.radians(NOISE_FLOOR_DEG)
_IDENTIFIED = 0.5  # conditional resolution / prior spread below which a parameter is identified
_PRIOR_WEIGHT = 0.2  # noise units per bound span: anchors only what the logs leave free
_FD_EPS = 1e-6  # in units of each parameter's bound span
_INITIAL_DELAY = 0.005  # s: off the zero bound, where a one-sided difference is all there is


def check_outputs(
    out: str | Path,
    report: str | Path | None,
    inputs: Sequence[str | Path],
    *,
    overwrite: bool = False,
) -> tuple[Path, Path]:
    """Check where a fit may write, before it runs: ``(params path, report path)``.

    * ``out`` must end in ``.yaml`` / ``.yml`` and ``report`` (default: ``out`` with ``.png``)
      in ``.png``; neither may be a folder, one of the ``inputs`` (fit logs, hold-out, initial
      parameters) or the other.
    * An existing ``out`` is replaced only if it is a params file written by a fit (its
      ``format`` header and a ``fit`` record), or with ``overwrite``; an existing report only
      with ``overwrite`` or when ``out`` is replaced as such (it is the fit's own report).

    Raises:
        ConfigError: naming the option (``--out``, ``--report``) and what is allowed.
    """
    params_path = Path(out)
    if params_path.is_dir() or not params_path.name:
        raise ConfigError(f"--out {str(out)!r} is a folder, not a file name")
    report_path = Path(report) if report else params_path.with_suffix(".png")
    checks = (("--out", params_path, (".yaml", ".yml")), ("--report", report_path, (".png",)))
    for flag, path, _ in checks:
        for given in inputs:
            same = path.resolve() == Path(given).resolve() or (
                path.exists() and Path(given).exists() and path.samefile(given)
            )
            if same:
                raise ConfigError(f"{flag} {str(path)!r} is one of the inputs; choose another file")
    for flag, path, suffixes in checks:
        if path.suffix.lower() not in suffixes:
            raise ConfigError(
                f"{flag} {str(path)!r} must end in {' or '.join(suffixes)} (the "
                f"{'parameters file' if flag == '--out' else 'PNG report'})"
            )
        if path.is_dir():
            raise ConfigError(f"{flag} {str(path)!r} is a folder, not a file name")
    if params_path.resolve() == report_path.resolve():
        raise ConfigError(f"--out and --report are the same file {str(params_path)!r}")
    ours = params_path.is_file() and is_params_file(params_path, fitted=True)
    if params_path.exists() and not (ours or overwrite):
        raise ConfigError(
            f"--out {str(params_path)!r} exists and is not a params file written by sysid; pass "
            "--overwrite to replace it"
        )
    if report_path.exists() and not (overwrite or ours or not params_path.exists()):
        raise ConfigError(f"--report {str(report_path)!r} exists; pass --overwrite to replace it")
    return params_path, report_path


def default_bounds(nominal: ModelParams) -> dict[str, tuple[float, float]]:
    """Bounds per vector entry (``ModelParams.names()``) from ``DEFAULT_BOUNDS``."""
    out: dict[str, tuple[float, float]] = {}
    for f in PER_JOINT:
        lo, hi = DEFAULT_BOUNDS[f]
        for j, name in enumerate(ARM_JOINT_NAMES):
            if f in ("kp", "kv", "damping"):
                v = getattr(nominal, f)[j]
                out[f"{f}.{name}"] = (lo * v, hi * v)
            else:
                out[f"{f}.{name}"] = (lo, hi)
    for f in ("delay", "gravity", "payload"):
        out[f] = DEFAULT_BOUNDS[f]
    for m in MOTOR_MODELS:
        out[f"torque_scale.{m}"] = DEFAULT_BOUNDS["torque_scale"]
    return out


@dataclass
class FitResult:
    """What ``identify`` found.

    Attributes:
        params: The identified parameters.
        initial: Where the fit started (the priors).
        bounds: ``name -> (low, high)`` of every vector entry.
        fitted: Names of the entries that were fitted (the rest were held).
        errors: RMS joint error (deg, all joints) per log, ``before`` (the shipped model, no
            delay) and ``after`` (identified):
            ``{"fit": {"before": [...], "after": [...]}, "holdout": {...}}``; and where the
            logs have efforts, the RMS effort error (mA, current-sensing joints) under
            ``"fit_effort"`` / ``"holdout_effort"``.
        iterations: Optimiser iterations.
        objective: Objective per iteration (half the sum of squared weighted residuals).
        wall_s: Wall time of the fit (s).
        logs: Sources of the fit logs; ``holdout``: of the held-out log (or None).
        uncertainty: ``name -> 1-sigma`` (parameter units) of every fitted entry.
        not_identified: ``name -> why`` of every requested entry the logs do not identify
            (held at its prior): the sentence names the prior and the excitation that would.
    """

    params: ModelParams
    initial: ModelParams
    bounds: dict[str, tuple[float, float]]
    fitted: tuple[str, ...]
    errors: dict[str, dict[str, list[float]]]
    iterations: int
    objective: list[float]
    wall_s: float
    logs: list[str]
    holdout: str | None = None
    replays: dict[str, list[ReplayResult]] = field(default_factory=dict, repr=False)
    uncertainty: dict[str, float] = field(default_factory=dict)
    not_identified: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON/YAML-ready summary: every parameter with its bounds, the errors, the fit."""
        names = ModelParams.names()
        x, x0 = self.params.to_vector(), self.initial.to_vector()
        return {
            "parameters": {
                n: {
                    "value": float(x[i]),
                    "initial": float(x0[i]),
                    "low": float(self.bounds[n][0]),
                    "high": float(self.bounds[n][1]),
                    "fitted": n in self.fitted,
                    "std": float(self.uncertainty[n]) if n in self.uncertainty else None,
                    "identified": n in self.fitted,
                }
                for i, n in enumerate(names)
            },
            "not_identified": dict(self.not_identified),
            "errors_rms_deg": {k: v for k, v in self.errors.items() if "effort" not in k},
            "errors_effort_rms_ma": {k: v for k, v in self.errors.items() if "effort" in k},
            "logs": self.logs,
            "holdout": self.holdout,
            "iterations": self.iterations,
            "wall_s": self.wall_s,
        }


def _check_bounds(bounds: dict[str, tuple[float, float]], x0: NDArray) -> tuple[NDArray, NDArray]:
    names = ModelParams.names()
    unknown = [k for k in bounds if k not in names]
    if unknown:
        raise ConfigError(f"bounds: unknown parameter {unknown[0]!r}; allowed: {list(names)}")
    missing = [k for k in names if k not in bounds]
    if missing:
        raise ConfigError(f"bounds: missing {missing}")
    lo = np.array([bounds[n][0] for n in names], dtype=np.float64)
    hi = np.array([bounds[n][1] for n in names], dtype=np.float64)
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()) or (hi <= lo).any():
        i = int(np.flatnonzero(~(hi > lo))[0]) if (hi <= lo).any() else 0
        raise ConfigError(
            f"bounds of {names[i]} must be finite with low < high; got [{lo[i]!r}, {hi[i]!r}]"
        )
    return lo, hi


class _Problem:
    """The residual over all fit logs, vectorised over parameter columns.

    Per log: the joint-angle errors over ``NOISE_FLOOR_DEG`` (weight 1/sqrt(samples): logs
    count equally) and, where the log has efforts on the current-sensing joints (and
    ``efforts``), the effort errors over ``EFFORT_FLOOR_MA``, weighted alike; then, with
    ``prior``, a small pull of every free parameter towards its start (``_PRIOR_WEIGHT`` per
    bound span).
    """

    def __init__(
        self,
        plans: list[ReplayPlan],
        base: mujoco.MjModel,
        x_full: NDArray,
        free: NDArray,
        lo: NDArray,
        hi: NDArray,
        nthread: int,
        efforts: bool = True,
        prior: bool = True,
    ) -> None:
        self.plans, self.base, self.nthread = plans, base, nthread
        self.x_full, self.free, self.lo, self.hi = x_full, free, lo, hi
        self.weights = [1.0 / (_ANGLE_UNIT * math.sqrt(p.log.q.size)) for p in plans]
        self.masks: list[NDArray | None] = []
        for p in plans:
            eff = np.asarray(p.log.effort)
            mask = np.isfinite(eff) & CURRENT_SENSING[None, :]
            self.masks.append(mask if efforts and mask.any() else None)
        self.z0 = (x_full[free] - lo[free]) / (hi[free] - lo[free])
        self.prior = prior
        self.pool: list[mujoco.MjModel] = []

    @property
    def n_logs(self) -> int:
        return len(self.plans)

    def params(self, z: NDArray) -> ModelParams:
        x = self.x_full.copy()
        x[self.free] = self.lo[self.free] + z * (self.hi[self.free] - self.lo[self.free])
        return ModelParams.from_vector(np.clip(x, self.lo, self.hi))

    def data_residual(self, z: NDArray) -> NDArray:
        """The log part of the residual, (rows, columns)."""
        cols = z.reshape(z.shape[0], -1)
        params = [self.params(cols[:, c]) for c in range(cols.shape[1])]
        parts = []
        for plan, w, mask in zip(self.plans, self.weights, self.masks, strict=True):
            sims = simulate(plan, self.base, params, self.nthread, self.pool)
            logged = np.asarray(plan.log.q)
            parts.append(np.stack([w * (s.q - logged).ravel() for s in sims], axis=1))
            if mask is not None:
                we = 1.0 / (EFFORT_FLOOR_MA * math.sqrt(mask.sum()))
                eff = np.asarray(plan.log.effort)[mask]
                parts.append(np.stack([we * (s.effort[mask] - eff) for s in sims], axis=1))
        return np.concatenate(parts, axis=0)

    def residual(self, z: NDArray) -> NDArray:
        cols = z.reshape(z.shape[0], -1)
        r = self.data_residual(cols)
        if not self.prior:
            return r
        return np.concatenate([r, _PRIOR_WEIGHT * (cols - self.z0[:, None])], axis=0)

    def jacobian(self, z: NDArray) -> tuple[NDArray, NDArray]:
        """``(data residual at z, its Jacobian)`` by forward differences (one batched call)."""
        n = z.size
        cols = np.column_stack([z, z[:, None] + _FD_EPS * np.eye(n)])
        # A column past the upper bound steps down instead (one-sided at the bound).
        step = np.where(z + _FD_EPS > 1.0, -_FD_EPS, _FD_EPS)
        cols[:, 1:] = z[:, None] + np.diag(step)
        r = self.data_residual(cols)
        return r[:, 0], (r[:, 1:] - r[:, :1]) / step[None, :]


def _rms_of(r: NDArray, n_logs: int) -> float:
    """The fit's RMS error (noise units) over the logs from a data residual."""
    return float(np.sqrt(np.sum(r**2) / max(1, n_logs)))


#: Groups ranked only after the servo and joint parameters: what the logs say about them
#: beyond what those explain (joint angles alone cannot tell a heavier arm from stiffer,
#: more damped servos: all of them scaled together move the arm the same).
_SECOND_STAGE = ("gravity", "payload", "torque_scale")


def _select_identifiable(
    jac: NDArray, names: list[str], n_logs: int
) -> tuple[list[int], dict[int, tuple[float, int | None]]]:
    """Indices (into ``names``) the logs identify, and for the others ``(resolution as a
    fraction of the prior spread, the identified parameter it moves most like)``.

    Pivoted QR of the Jacobian (columns in units of each parameter's bound span): the
    parameters in order of what the logs say about each given those before it; the servo and
    joint parameters first, then ``_SECOND_STAGE`` given the ones kept of those."""
    from scipy.linalg import qr

    if jac.shape[1] == 0:
        return [], {}
    floor = math.sqrt(n_logs)  # one noise unit RMS on every log
    prior_spread = 1.0 / math.sqrt(12.0)  # a uniform prior over the bounds, in span units
    norms = np.linalg.norm(jac, axis=0)
    keep: list[int] = []
    held: dict[int, tuple[float, int | None]] = {}
    second = [i for i, n in enumerate(names) if n.split(".")[0] in _SECOND_STAGE]
    first = [i for i in range(len(names)) if i not in second]
    for stage in (first, second):
        if not stage:
            continue
        cols = jac[:, stage]
        if keep:  # what the kept parameters cannot explain
            q, _ = np.linalg.qr(jac[:, keep])
            cols = cols - q @ (q.T @ cols)
        _, r, piv = qr(cols, mode="economic", pivoting=True)
        diag = np.zeros(len(stage))
        diag[: min(r.shape)] = np.abs(np.diag(r))
        for k, p in enumerate(piv.tolist()):
            i = stage[p]
            res = floor / diag[k] / prior_spread if diag[k] > 0 else math.inf
            if res <= _IDENTIFIED:
                keep.append(i)
                continue
            like = None
            if keep and norms[i] > 0:
                cos = [
                    abs(float(jac[:, i] @ jac[:, j])) / (norms[i] * norms[j] + 1e-300) for j in keep
                ]
                if max(cos) > 0.5:
                    like = keep[int(np.argmax(cos))]
            held[i] = (res, like)
    return sorted(keep), held


def _describe_held(name: str, value: float, res: float, like: str | None) -> str:
    group = name.split(".")[0]
    unit = _UNITS_SHORT.get(group, "")
    what = name.replace(".", " of ", 1) if "." in name else name
    why = (
        "not excited by these logs"
        if not math.isfinite(res) or res > 1.0
        else f"weakly excited (resolution {res:.2g} of its prior spread)"
    )
    if like is not None:
        why += f"; it moves the fit as {like} does"
    return (
        f"the {what} is not identified by these logs ({why}): kept at {value:.4g}{unit}"
        f" ({PRIORS[group]['source'] if group in PRIORS else 'prior'}); identify it with "
        f"{EXCITATION[group]}"
    )


_UNITS_SHORT = {
    "kp": " N m/rad",
    "kv": " N m s/rad",
    "damping": " N m s/rad",
    "frictionloss": " N m",
    "armature": " kg m^2",
    "delay": " s",
    "gravity": "x",
    "payload": " kg",
    "torque_scale": "x",
}


def replay_error(
    logs: Sequence[JointLog],
    params: ModelParams,
    *,
    moving_time: float = DEFAULT_MOVING_TIME,
    accel_time: float = DEFAULT_ACCEL_TIME,
    setpoint: str = "equilibrium",
    scene: str = "scene",
    speed_limit: bool = True,
) -> list[ReplayResult]:
    """Replay every log with ``params``; the results carry the errors."""
    base = load_model(scene)
    return [
        ReplayPlan(log, base, moving_time, accel_time, setpoint, speed_limit).replay(base, params)
        for log in logs
    ]


def _check_fit_inputs(
    logs: Sequence[JointLog],
    holdout: JointLog | None,
    fit: Sequence[str],
    max_iter: int,
    nthread: int,
) -> None:
    """``identify``'s refusals before anything is simulated."""
    if not logs:
        raise ConfigError("identify needs at least one fit log")
    for log in (*logs, *([holdout] if holdout is not None else [])):
        if log.commands is None or len(log.commands) == 0:
            raise ConfigError(
                f"log {log.source!r} has no commands: identification needs the goals the "
                "servos were sent (record the /<robot>/commands/* topics)"
            )
    bad = [g for g in fit if g not in FIT_GROUPS]
    if bad or not fit:
        raise ConfigError(f"fit groups must be a non-empty subset of {FIT_GROUPS}; got {list(fit)}")
    check_number(max_iter, "max_iter", 1, 1000, integer=True)
    check_number(nthread, "nthread", 1, 1024, integer=True)


def _start_point(
    nominal: ModelParams,
    initial: ModelParams | None,
    bounds: dict[str, tuple[float, float]] | None,
    fit: Sequence[str],
) -> tuple[ModelParams, ModelParams, dict[str, tuple[float, float]]]:
    """The prior, the initial point and the bounds of a fit. The prior is the initial point
    given, or the shipped model, whose fit starts the delay off its zero bound (one-sided
    differences there) but holds it at 0 if the logs do not tell."""
    prior = nominal if initial is None else initial
    if initial is None:
        initial = nominal.replace(delay=_INITIAL_DELAY if "delay" in fit else 0.0)
    return prior, initial, default_bounds(nominal) | dict(bounds or {})


def _hold_unidentified(
    probe: _Problem, requested: NDArray, x0: NDArray, x_prior: NDArray
) -> tuple[NDArray, dict[str, str]]:
    """The entries the logs identify (from the probe's Jacobian at the start), and why each
    other requested entry is held: it goes back to its prior in ``x0`` (in place)."""
    names = ModelParams.names()
    _, jac0 = probe.jacobian(probe.z0)
    req_names = [n for n, f in zip(names, requested, strict=True) if f]
    keep, held = _select_identifiable(jac0, req_names, len(probe.plans))
    idx = np.flatnonzero(requested)
    free = np.zeros_like(requested)
    free[idx[keep]] = True
    not_identified: dict[str, str] = {}
    for k, (res, like) in held.items():
        n = req_names[k]
        x0[idx[k]] = x_prior[idx[k]]
        not_identified[n] = _describe_held(
            n, float(x0[idx[k]]), res, None if like is None else req_names[like]
        )
    return free, not_identified


def _uncertainty(
    problem: _Problem, z: NDArray, n_logs: int, span: NDArray, free: NDArray
) -> dict[str, float]:
    """One standard deviation of each fitted entry, from the Jacobian at the optimum (the
    residual's RMS, at least 1, as the noise scale)."""
    r, jac = problem.jacobian(np.asarray(z, dtype=np.float64))
    sigma = max(1.0, _rms_of(r, n_logs)) * math.sqrt(n_logs)
    cov = np.linalg.pinv(jac.T @ jac)
    std = sigma * np.sqrt(np.clip(np.diag(cov), 0.0, None)) * span
    fitted_names = [n for n, f in zip(ModelParams.names(), free, strict=True) if f]
    return {n: float(v) for n, v in zip(fitted_names, std, strict=True)}


def _fit_errors(
    logs: Sequence[JointLog],
    holdout: JointLog | None,
    nominal: ModelParams,
    params: ModelParams,
    kw: dict[str, Any],
) -> tuple[dict[str, dict[str, list[float]]], dict[str, Any]]:
    """The replay errors before (nominal) and after (fitted) on the fit logs and the
    holdout, and the replays themselves."""
    before = replay_error(logs, nominal, **kw)
    after = replay_error(logs, params, **kw)
    errors = {
        "fit": {"before": [r.rms_all_deg for r in before], "after": [r.rms_all_deg for r in after]}
    }
    if any(log.has_effort for log in logs):
        errors["fit_effort"] = {
            "before": [r.effort_rms_ma for r in before],
            "after": [r.effort_rms_ma for r in after],
        }
    replays: dict[str, Any] = {"fit_before": before, "fit_after": after}
    if holdout is not None:
        hb = replay_error([holdout], nominal, **kw)
        ha = replay_error([holdout], params, **kw)
        errors["holdout"] = {"before": [hb[0].rms_all_deg], "after": [ha[0].rms_all_deg]}
        if holdout.has_effort:
            errors["holdout_effort"] = {
                "before": [hb[0].effort_rms_ma],
                "after": [ha[0].effort_rms_ma],
            }
        replays.update(holdout_before=hb, holdout_after=ha)
    return errors, replays


def identify(
    logs: Sequence[JointLog],
    *,
    holdout: JointLog | None = None,
    initial: ModelParams | None = None,
    bounds: dict[str, tuple[float, float]] | None = None,
    fit: Sequence[str] = DEFAULT_FIT,
    moving_time: float = DEFAULT_MOVING_TIME,
    accel_time: float = DEFAULT_ACCEL_TIME,
    setpoint: str = "equilibrium",
    max_iter: int = 30,
    nthread: int = 2,
    scene: str = "scene",
    verbose: bool = False,
    efforts: bool = True,
    select: bool = True,
    speed_limit: bool = True,
) -> FitResult:
    """Fit ``ModelParams`` to logs that carry their commands.

    Args:
        logs: Fit logs (each must have commands: sysid needs to know what the servos were told).
        holdout: A log kept out of the fit, to report the error on.
        initial: Starting point and prior (default: the shipped model, delay 5 ms).
        bounds: ``name -> (low, high)`` per entry of ``ModelParams.names()`` (default
            ``default_bounds(nominal)``; entries left out get their defaults).
        fit: Groups to fit (of ``FIT_GROUPS``); the others stay at ``initial``.
        moving_time, accel_time: Profile times for goals the logs do not time (bags).
        setpoint: Where the servo setpoints start (``replay.SETPOINTS``): ``"equilibrium"``
            (a real arm at rest) or ``"logged"`` (a simulation reset with ``ctrl = qpos``, as
            ``rx150 run-script`` starts: on its logs the fit can reach zero error).
        max_iter: Optimiser iteration limit.
        nthread: Simulation threads.
        scene: Shipped model to simulate.
        verbose: Print the optimiser's per-iteration table to stderr.
        efforts: Fit the logs' efforts too, where they have any.
        select: Hold (and name) the parameters the logs do not identify; False fits every
            entry of ``fit`` whatever the logs say (no prior pull either).
        speed_limit: Cap profiles faster than a motor turns, as ``rx150 run-script`` does.

    Raises:
        ConfigError: no logs, a log without commands, unknown group, bad bounds, or an
            initial point outside the bounds.
    """
    _check_fit_inputs(logs, holdout, fit, max_iter, nthread)
    base = load_model(scene)
    nominal = ModelParams.from_model(base)
    prior, initial, bounds = _start_point(nominal, initial, bounds, fit)
    x0 = initial.to_vector()
    lo, hi = _check_bounds(bounds, x0)
    names = ModelParams.names()
    outside = np.flatnonzero((x0 < lo) | (x0 > hi))
    if outside.size:
        i = int(outside[0])
        raise ConfigError(
            f"initial {names[i]} = {x0[i]:g} is outside its bounds [{lo[i]:g}, {hi[i]:g}]"
        )
    requested = np.array([n.split(".")[0] in fit for n in names])
    plans = [ReplayPlan(log, base, moving_time, accel_time, setpoint, speed_limit) for log in logs]
    t0 = time.perf_counter()
    not_identified: dict[str, str] = {}
    free = requested.copy()
    if select:
        probe = _Problem(plans, base, x0, requested, lo, hi, nthread, efforts, prior=False)
        free, not_identified = _hold_unidentified(probe, requested, x0, prior.to_vector())
    problem = _Problem(plans, base, x0, free, lo, hi, nthread, efforts, prior=select)
    z0 = problem.z0
    out = io.StringIO()
    trace: list = []
    z = z0
    if z0.size:
        z, trace = minimize.least_squares(
            z0,
            problem.residual,
            bounds=[np.zeros_like(z0), np.ones_like(z0)],
            eps=_FD_EPS,
            max_iter=max_iter,
            verbose=minimize.Verbosity.ITER if verbose else minimize.Verbosity.SILENT,
            output=sys.stderr if verbose else out,  # progress never on stdout (--json)
        )
    params = problem.params(z)
    uncertainty = _uncertainty(problem, z, len(plans), (hi - lo)[free], free) if z.size else {}
    wall = time.perf_counter() - t0
    kw = {
        "moving_time": moving_time,
        "accel_time": accel_time,
        "setpoint": setpoint,
        "scene": scene,
        "speed_limit": speed_limit,
    }
    errors, replays = _fit_errors(logs, holdout, nominal, params, kw)
    return FitResult(
        params=params,
        initial=initial,
        bounds=bounds,
        fitted=tuple(n for n, f in zip(names, free, strict=True) if f),
        errors=errors,
        iterations=len(trace),
        objective=[float(e.objective) for e in trace],
        wall_s=wall,
        logs=[log.source for log in logs],
        holdout=holdout.source if holdout is not None else None,
        replays=replays,
        uncertainty=uncertainty,
        not_identified=not_identified,
    )


def plot_report(result: FitResult, path: str | Path) -> Path:
    """PNG report: objective per iteration, error per log before/after, identified/initial."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 9), dpi=80)
    ax_obj, ax_err, ax_par = fig.subplots(3, 1, height_ratios=(1, 1, 1.4))
    fig.subplots_adjust(left=0.08, right=0.98, top=0.95, bottom=0.17, hspace=0.45)
    if result.objective:
        ax_obj.semilogy(np.arange(len(result.objective)), result.objective, marker="o")
    ax_obj.set_xlabel("iteration")
    ax_obj.set_ylabel("objective")
    ax_obj.set_title(
        f"sysid: {len(result.logs)} fit log(s), {result.iterations} iterations, "
        f"{result.wall_s:.1f} s; command delay {1e3 * result.params.delay:.1f} ms"
    )
    labels, before, after = [], [], []
    for group, e in result.errors.items():
        for i, (b, a) in enumerate(zip(e["before"], e["after"], strict=True)):
            labels.append(f"{group} {i}")
            before.append(b)
            after.append(a)
    xs = np.arange(len(labels))
    ax_err.bar(xs - 0.2, before, 0.4, label="shipped model")
    ax_err.bar(xs + 0.2, after, 0.4, label="identified")
    ax_err.set_xticks(xs, labels)
    ax_err.set_ylabel("replay RMS (deg)")
    ax_err.legend()
    names = ModelParams.names()
    x, x0 = result.params.to_vector(), result.initial.to_vector()
    ratio = np.where(x0 != 0, x / np.where(x0 == 0, 1, x0), np.nan)
    ax_par.bar(
        np.arange(len(names)), ratio, color=["C2" if n in result.fitted else "0.7" for n in names]
    )
    ax_par.axhline(1.0, color="k", lw=0.8)
    ax_par.set_xticks(np.arange(len(names)), names, rotation=70, fontsize=7)
    ax_par.set_ylabel("identified / initial")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return write_atomic(out, buf.getvalue())
