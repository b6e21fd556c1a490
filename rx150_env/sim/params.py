"""Identified model parameters: what ``rx150 sysid`` fits and every model loader can apply.

``ModelParams`` holds, per arm joint (``ARM_JOINT_NAMES`` order), the servo stiffness ``kp``
(N m/rad) and damping ``kv`` (N m s/rad) of the position actuator, the joint's viscous
``damping`` (N m s/rad), Coulomb ``frictionloss`` (N m) and reflected rotor ``armature``
(kg m^2), and one command ``delay`` (s) shared by all joints: a goal sent at ``t`` reaches the
servo at ``t + delay``. Then what a real arm differs in beyond its servos: ``gravity`` (one mass
scale of every link the arm moves: mass and inertia, so the gravity torque it holds), a
``payload`` (kg, a point mass at the ``ee_gripper`` site) and ``torque_scale`` (per motor model,
``rx150_env.sim.motors.MOTOR_MODELS``: the factor on the datasheet constants that map current and
PWM to torque; the simulated driver's PWM and current modes run on them, and the efforts a log
records are converted with them). The joints' static (Coulomb) friction is ``frictionloss``.
Each field's prior and its source are in ``PRIORS``.

``apply_model_params(model, params)`` writes them into a compiled ``MjModel`` (the delay goes
into MuJoCo's native ``actuator_delay``, which needs a history buffer compiled in:
``rx150_env.sim.model.load_model(params=...)`` and ``compile_model`` reserve one).
``save_params``/``load_params`` keep them in a versioned YAML file (schema: docs/logs.md).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import yaml
from numpy.typing import NDArray

from rx150_env.arm.kinematics import ARM_JOINT_NAMES
from rx150_env.errors import (
    ConfigError,
    Each,
    LoadError,
    Number,
    check_attributes,
    check_keys,
)
from rx150_env.sim.assets import asset_path
from rx150_env.sim.delay import MAX_DELAY_S, history_samples
from rx150_env.sim.inertia import add_point_mass, subtree_bodies, subtree_masses
from rx150_env.sim.motors import MOTOR_MODELS
from rx150_env.yaml_io import load_yaml, write_atomic

__all__ = [
    "ModelParams",
    "is_params_file",
    "PER_JOINT",
    "PARAM_UNITS",
    "PARAM_RULES",
    "DEFAULT_BOUNDS",
    "apply_model_params",
    "save_params",
    "load_params",
    "ParamsFile",
    "PARAMS_FORMAT",
    "PARAMS_VERSION",
    "PRIORS",
    "PAYLOAD_SITE",
]

#: The per-joint fields, in vector order.
PER_JOINT = ("kp", "kv", "damping", "frictionloss", "armature")
PARAM_UNITS = {
    "kp": "N m/rad",
    "kv": "N m s/rad",
    "damping": "N m s/rad",
    "frictionloss": "N m",
    "armature": "kg m^2",
    "delay": "s",
    "gravity": "x",
    "payload": "kg",
    "torque_scale": "x",
}
#: Physical limits every value must respect (loading refuses values outside them).
_LIMITS = {
    "kp": (1e-3, 1e4),
    "kv": (0.0, 1e3),
    "damping": (0.0, 1e3),
    "frictionloss": (0.0, 100.0),
    "armature": (0.0, 10.0),
    "delay": (0.0, MAX_DELAY_S),
    "gravity": (0.1, 3.0),
    "payload": (0.0, 1.0),
    "torque_scale": (0.1, 5.0),
}
#: Default fit bounds: (low, high) as factors of the nominal value for the first three
#: fields, absolute values for frictionloss (N m), armature (kg m^2), delay (s), gravity (x),
#: payload (kg) and torque_scale (x).
DEFAULT_BOUNDS: dict[str, tuple[float, float]] = {
    "kp": (0.25, 4.0),
    "kv": (0.2, 5.0),
    "damping": (0.0, 10.0),
    "frictionloss": (0.0, 1.0),
    "armature": (0.0005, 0.05),
    "delay": (0.0, 0.05),
    "gravity": (0.5, 1.5),
    "payload": (0.0, 0.3),
    "torque_scale": (0.5, 1.5),
}
#: The prior of every field (what a fit starts from and keeps where a log does not excite the
#: field), with its source: written into every ``params.yaml``.
PRIORS: dict[str, dict[str, Any]] = {
    "kp": {"prior": "the MJCF's position-actuator kp", "source": "assets/rx150.xml"},
    "kv": {"prior": "the MJCF's position-actuator kv", "source": "assets/rx150.xml"},
    "damping": {"prior": "the MJCF's joint damping", "source": "assets/rx150.xml"},
    "frictionloss": {
        "prior": 0.1,
        "source": "assets/rx150.xml (0.1 N m every joint); a real arm measured 0.07-0.28 N m "
        "(half the holding-torque gap between approach directions, issue 31)",
    },
    "armature": {"prior": "the MJCF's armature", "source": "assets/rx150.xml (rotor inertia)"},
    "delay": {"prior": 0.0, "source": "none: the bus and driver latency is arm-specific"},
    "gravity": {
        "prior": 1.0,
        "source": "URDF masses (rx150_derived_si.yaml); a real arm held 0.76-0.85x their "
        "gravity torque at the shoulder (issue 31)",
    },
    "payload": {"prior": 0.0, "source": "none: what the gripper carries"},
    "torque_scale": {
        "prior": 1.0,
        "source": "ROBOTIS datasheets at 12 V: XM430-W350 4.1 N m stall, 1.783 N m/A; "
        "XL430-W250 1.5 N m stall (FACTS.md section 9)",
    },
}
#: The site the payload hangs at.
PAYLOAD_SITE = "ee_gripper"
_SCALARS = ("delay", "gravity", "payload")
PARAMS_FORMAT = "rx150-model-params"
PARAMS_VERSION = 1
_MAX_FILE_BYTES = 1024 * 1024
_N = len(ARM_JOINT_NAMES)


#: The rule of every field of ``ModelParams`` (the package's one config grammar,
#: ``rx150_env.errors``): a number per joint, per motor model, or one.
PARAM_RULES = {
    **{
        name: Each(
            ARM_JOINT_NAMES,
            Number(*_LIMITS[name], unit=PARAM_UNITS[name]),
            "one number per joint",
        )
        for name in PER_JOINT
    },
    **{name: Number(*_LIMITS[name], unit=PARAM_UNITS[name]) for name in _SCALARS},
    "torque_scale": Each(
        MOTOR_MODELS, Number(*_LIMITS["torque_scale"], unit="x"), "one per motor model"
    ),
}


@dataclass(frozen=True)
class ModelParams:
    """Servo and joint parameters of the five arm joints, and the command delay.

    Attributes:
        kp: Servo stiffness per joint (N m/rad).
        kv: Servo damping per joint (N m s/rad).
        damping: Joint viscous damping (N m s/rad).
        frictionloss: Joint Coulomb friction (N m).
        armature: Reflected rotor inertia (kg m^2).
        delay: Command delay (s), in [0, ``MAX_DELAY_S``].
        gravity: Mass (and inertia) scale of every body the arm moves (x; 1: the URDF's).
        payload: Point mass at the ``ee_gripper`` site (kg).
        torque_scale: Per motor model (``MOTOR_MODELS``), the factor on the datasheet
            current/PWM-to-torque constants (x; 1: the datasheet's).
    """

    kp: tuple[float, ...]
    kv: tuple[float, ...]
    damping: tuple[float, ...]
    frictionloss: tuple[float, ...]
    armature: tuple[float, ...]
    delay: float = 0.0
    gravity: float = 1.0
    payload: float = 0.0
    torque_scale: tuple[float, ...] = (1.0, 1.0)

    def __post_init__(self) -> None:
        check_attributes(self, PARAM_RULES)

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> ModelParams:
        """The parameters a compiled RX150 model carries now (the shipped model: nominal).

        ``gravity``, ``payload`` and ``torque_scale`` are relative to the model's own masses
        and the datasheet: a model cannot tell them, so they come back at their priors."""
        act = [model.actuator(n).id for n in ARM_JOINT_NAMES]
        dof = [int(model.jnt_dofadr[model.joint(n).id]) for n in ARM_JOINT_NAMES]
        return cls(
            kp=model.actuator_gainprm[act, 0],
            kv=-model.actuator_biasprm[act, 2],
            damping=model.dof_damping[dof],
            frictionloss=model.dof_frictionloss[dof],
            armature=model.dof_armature[dof],
            delay=float(model.actuator_delay[act].max()),
        )

    @classmethod
    def nominal(cls) -> ModelParams:
        """The shipped model's values (delay 0)."""
        return cls.from_model(mujoco.MjModel.from_xml_path(str(asset_path("rx150"))))

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Vector entry names: ``kp.waist`` ... ``armature.wrist_rotate``, ``delay``,
        ``gravity``, ``payload``, ``torque_scale.XM430-W350``, ``torque_scale.XL430-W250``."""
        return (
            tuple(f"{f}.{j}" for f in PER_JOINT for j in ARM_JOINT_NAMES)
            + _SCALARS
            + tuple(f"torque_scale.{m}" for m in MOTOR_MODELS)
        )

    def to_vector(self) -> NDArray[np.float64]:
        """(30,) values in ``names()`` order."""
        return np.array(
            [v for f in PER_JOINT for v in getattr(self, f)]
            + [getattr(self, f) for f in _SCALARS]
            + list(self.torque_scale)
        )

    @classmethod
    def from_vector(cls, x: NDArray) -> ModelParams:
        """Inverse of ``to_vector``."""
        x = np.asarray(x, dtype=np.float64)
        n = len(cls.names())
        if x.shape != (n,):
            raise ConfigError(f"a parameter vector has {n} entries")
        parts: dict[str, Any] = {f: x[i * _N : (i + 1) * _N] for i, f in enumerate(PER_JOINT)}
        k = len(PER_JOINT) * _N
        for i, f in enumerate(_SCALARS):
            parts[f] = float(x[k + i])
        parts["torque_scale"] = x[k + len(_SCALARS) :]
        return cls(**parts)

    def to_dict(self) -> dict[str, Any]:
        """Plain lists and floats (YAML/JSON ready)."""
        d: dict[str, Any] = {f: list(getattr(self, f)) for f in PER_JOINT}
        for f in _SCALARS:
            d[f] = getattr(self, f)
        d["torque_scale"] = list(self.torque_scale)
        return d

    def replace(self, **changes: Any) -> ModelParams:
        """A copy with some fields changed."""
        values = {f.name: getattr(self, f.name) for f in fields(self) if f.init}
        values.update(changes)
        return ModelParams(**values)


def apply_model_params(model: mujoco.MjModel, params: ModelParams) -> mujoco.MjModel:
    """Write ``params`` into a compiled RX150 ``model`` in place (and return it).

    The servo, joint and delay fields are set; ``gravity`` and ``payload`` scale and add to the
    model's own inertials, so apply them to a freshly compiled model (or restore its inertial
    fields, ``rx150_env.sim.inertia.INERTIAL_FIELDS``, first); at their priors (1, 0) nothing
    of the inertials is written: the nominal model stays bit for bit. ``torque_scale`` lives
    outside the model (the simulated driver's PWM and current modes, effort units).

    Raises:
        ConfigError: the model lacks the RX150 joints/actuators, or ``params.delay > 0`` and
            the model was compiled without a large enough actuator history (compile it with
            ``rx150_env.sim.model.load_model(params=...)`` or ``compile_model``).
    """
    if not isinstance(params, ModelParams):
        raise ConfigError(f"params must be a ModelParams; got {type(params).__name__}")
    try:
        act = [model.actuator(n).id for n in ARM_JOINT_NAMES]
        dof = [int(model.jnt_dofadr[model.joint(n).id]) for n in ARM_JOINT_NAMES]
    except KeyError as exc:
        raise ConfigError(
            f"model is not an RX150 model: it needs joints and actuators {ARM_JOINT_NAMES}"
        ) from exc
    if params.delay > 0:
        need = history_samples(params.delay, model.opt.timestep)
        have = int(model.actuator_history[act, 0].min())
        if have < need:
            raise ConfigError(
                f"delay {params.delay:g} s needs an actuator history of {need} samples; the "
                f"model has {have}: compile it with rx150_env.sim.model.load_model(params=...) or "
                "compile_model(xml, params)"
            )
    kp = np.array(params.kp)
    model.actuator_gainprm[act, 0] = kp
    model.actuator_biasprm[act, 1] = -kp
    model.actuator_biasprm[act, 2] = -np.array(params.kv)
    model.dof_damping[dof] = params.damping
    model.dof_frictionloss[dof] = params.frictionloss
    model.dof_armature[dof] = params.armature
    model.actuator_delay[act] = params.delay
    if params.gravity != 1.0 or params.payload > 0.0:
        _apply_inertials(model, params.gravity, params.payload)
    return model


def _apply_inertials(model: mujoco.MjModel, gravity: float, payload: float) -> None:
    """Scale the arm's moving bodies by ``gravity`` and fold ``payload`` in at the gripper."""
    try:
        site = model.site(PAYLOAD_SITE)
    except KeyError as exc:
        raise ConfigError(
            f"model is not an RX150 model: it needs the site {PAYLOAD_SITE!r}"
        ) from exc
    root = int(model.jnt_bodyid[model.joint(ARM_JOINT_NAMES[0]).id])
    arm = subtree_bodies(model, root)
    mass = model.body_mass.copy()
    mass[arm] *= gravity
    model.body_inertia[arm] *= gravity
    if payload > 0.0:
        b = int(site.bodyid[0])
        mass[b], model.body_ipos[b], model.body_iquat[b], model.body_inertia[b] = add_point_mass(
            mass[b],
            model.body_ipos[b].copy(),
            model.body_iquat[b].copy(),
            model.body_inertia[b].copy(),
            payload,
            model.site_pos[site.id].copy(),
        )
    model.body_mass[:] = mass
    model.body_subtreemass[:] = subtree_masses(model, mass)


# ---------------------------------------------------------------------------------------------
# params.yaml


@dataclass(frozen=True)
class ParamsFile:
    """A loaded ``params.yaml``: the parameters and what the fit recorded about them.

    Attributes:
        params: The identified parameters.
        bounds: ``name -> (low, high)`` per vector entry (``ModelParams.names()``), if recorded.
        fit: The fit's record (logs, errors before/after, optimiser summary), as loaded.
    """

    params: ModelParams
    bounds: dict[str, tuple[float, float]]
    fit: dict[str, Any]


def save_params(
    path: str | Path,
    params: ModelParams,
    *,
    bounds: dict[str, tuple[float, float]] | None = None,
    fit: dict[str, Any] | None = None,
) -> Path:
    """Write a versioned ``params.yaml`` (see docs/logs.md for the schema)."""
    doc: dict[str, Any] = {
        "format": PARAMS_FORMAT,
        "version": PARAMS_VERSION,
        "joints": list(ARM_JOINT_NAMES),
        "units": dict(PARAM_UNITS),
        "params": params.to_dict(),
        "priors": PRIORS,
    }
    if bounds is not None:
        doc["bounds"] = {k: [float(lo), float(hi)] for k, (lo, hi) in bounds.items()}
    if fit is not None:
        doc["fit"] = fit
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    return write_atomic(out, yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))


def is_params_file(path: str | Path, *, fitted: bool = False) -> bool:
    """Whether ``path`` is a params file: a YAML mapping whose ``format`` header is
    ``PARAMS_FORMAT`` (with ``fitted``: also a ``fit`` record, as ``rx150 sysid`` writes)."""
    try:
        doc = load_yaml(path, "params file", _MAX_FILE_BYTES)
    except LoadError:
        return False
    return (
        isinstance(doc, dict)
        and doc.get("format") == PARAMS_FORMAT
        and (not fitted or isinstance(doc.get("fit"), dict))
    )


def load_params(path: str | Path) -> ParamsFile:
    """Read a ``params.yaml`` written by ``save_params`` (or by hand).

    Only ``params`` is required besides ``format``/``version``; ``bounds`` and ``fit`` are kept
    as written. The file is read with ``rx150_env.yaml_io.load_yaml`` (plain data only, no code
    runs) and refused above 1 MiB.

    Raises:
        LoadError: missing/oversized file, not YAML or an unsafe tag, wrong format or
            version, or a value out of range (the message names the field).
    """
    p = Path(path)
    doc = load_yaml(p, "params file", _MAX_FILE_BYTES)
    if not isinstance(doc, dict):
        raise LoadError(f"params file {str(p)!r} must hold a mapping")
    if doc.get("format") != PARAMS_FORMAT:
        raise LoadError(f"{str(p)!r}: format must be {PARAMS_FORMAT!r}; got {doc.get('format')!r}")
    if doc.get("version") != PARAMS_VERSION:
        raise LoadError(
            f"{str(p)!r}: version must be {PARAMS_VERSION} (this rx150-env reads version "
            f"{PARAMS_VERSION}); got {doc.get('version')!r}"
        )
    try:
        check_keys(
            doc,
            ("format", "version", "joints", "units", "params", "priors", "bounds", "fit"),
            "file",
        )
        if doc.get("joints", list(ARM_JOINT_NAMES)) != list(ARM_JOINT_NAMES):
            raise ConfigError(f"joints must be {list(ARM_JOINT_NAMES)}; got {doc.get('joints')!r}")
        raw = doc.get("params")
        if not isinstance(raw, dict):
            raise ConfigError("params must be a mapping of kp, kv, damping, frictionloss, ...")
        check_keys(raw, (*PER_JOINT, *_SCALARS, "torque_scale"), "params")
        # gravity, payload and torque_scale arrived later: a file without them has the priors.
        missing = [k for k in (*PER_JOINT, "delay") if k not in raw]
        if missing:
            raise ConfigError(f"params: missing {missing}")
        params = ModelParams(**raw)
        bounds: dict[str, tuple[float, float]] = {}
        for name, pair in (doc.get("bounds") or {}).items():
            if name not in ModelParams.names():
                raise ConfigError(f"bounds: unknown parameter {name!r}")
            if not (isinstance(pair, list) and len(pair) == 2):
                raise ConfigError(f"bounds.{name} must be [low, high]; got {pair!r}")
            bounds[name] = (float(pair[0]), float(pair[1]))
        fit = doc.get("fit") or {}
        if not isinstance(fit, dict):
            raise ConfigError("fit must be a mapping")
    except ConfigError as exc:
        raise LoadError(f"{str(p)!r}: {exc}") from exc
    return ParamsFile(params, bounds, fit)
