"""Domain randomisation: a validated recipe, one episode's draw, and writing it into an MjModel.

Three pieces, in the order an environment uses them:

* ``RandomizationRecipe`` (``load_recipe``): what varies and over which range. Built from
  ``None`` (nothing), ``"default"`` (``DEFAULT_RECIPE``), a mapping or a YAML file, and
  validated like every other config: an unknown key or a range outside what is allowed raises
  ``ConfigError`` naming the key and the allowed range.
* ``DomainRandomizer.sample``: one episode's values from a ``np.random.Generator`` (one call to
  ``rng.random``, so the same generator state always draws the same values).
* ``DomainRandomizer.apply``: writes them into the ``MjModel`` from the nominal arrays saved when
  the randomiser was built, always ``nominal * scale`` and never scaling in place, so the model
  is exactly nominal again whenever the identity is applied (no drift, however many resets).
  "Nominal" is whatever model it is given: apply identified parameters (``model_params``) first
  and the randomisation varies around them.

The observation side (calibration offsets and sensor noise) does not touch the model:
``DomainRandomizer.observe_joints`` corrupts what the policy reads, the physics and the DH
scoring keep the true joints.

Modelling choices (why):

* Servo stiffness scales the position servo's kp in both places MuJoCo keeps it
  (``gainprm[0]`` and ``-biasprm[1]``), damping its kv (``-biasprm[2]``): force
  ``kp (ctrl - q) - kv qdot`` keeps its form. Each servo draws its own scales.
* Link masses scale each body's mass and its inertia by the same factor (a uniformly denser
  link: centre of mass and principal axes unchanged).
* The payload is a point mass at the end-effector site, folded into the body that carries the
  site (new mass, centre of mass by the lever rule, inertia by the parallel-axis theorem,
  re-diagonalised). An ``MjModel`` cannot gain a body, and a shipped massless payload body would
  change the body count and ids of every randomised model; folding keeps the model's layout
  identical, works on any model handed in (identified or not) and is exact for the static torque
  m g r.
* Command delay uses MuJoCo 4's native actuator delay: the model needs a control history
  buffer, declared at compile time (``add_command_history``); with the buffer and zero delay the
  physics is bit-identical to the model without one. MuJoCo reads the delayed command with a
  zero-order hold, so a delay takes effect in whole physics steps; the draw is rounded to the
  nearest step, added to the model's own (identified) delay, and the value reported is the
  extra delay the servos see.
* Gravity tilt rotates ``opt.gravity`` by the drawn angle towards a uniformly drawn horizontal
  direction: the base mounted off level.
* The derived constants MuJoCo computes at compile time (``mj_setConst``: constraint
  regularisation weights) stay the nominal model's; they shape solver softness only, and
  recomputing them would cost more than the rest of a reset.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from rx150_env.errors import (
    ConfigError,
    Interval,
    Number,
    check_attributes,
    check_choice,
    check_keys,
    check_number,
)
from rx150_env.sim.delay import history_samples
from rx150_env.sim.inertia import add_point_mass
from rx150_env.yaml_io import load_yaml

__all__ = [
    "RandomizationRecipe",
    "corrupt_readings",
    "DEFAULT_RECIPE",
    "RECIPE_LIMITS",
    "RECIPE_RULES",
    "load_recipe",
    "EpisodeDraw",
    "DomainRandomizer",
    "add_command_history",
    "RANDOMIZED_FIELDS",
]

#: Largest recipe file read (a recipe is a dozen lines).
MAX_RECIPE_BYTES = 64 * 1024

# Range keys: (lowest allowed, highest allowed, unit, identity value). A range [a, b] must have
# lowest <= a <= b <= highest; the identity is what "not randomised" means.
_RANGES: dict[str, tuple[float, float, str, float]] = {
    "servo_stiffness": (0.1, 10.0, "x kp", 1.0),
    "servo_damping": (0.0, 10.0, "x kv", 1.0),
    "joint_damping": (0.0, 10.0, "x", 1.0),
    "joint_frictionloss": (0.0, 10.0, "x", 1.0),
    "joint_armature": (0.0, 10.0, "x", 1.0),
    "link_mass": (0.1, 10.0, "x", 1.0),
    "payload_mass": (0.0, 0.5, "kg", 0.0),
    "calibration_offset": (-0.1, 0.1, "rad", 0.0),
    "command_delay": (0.0, 0.05, "s", 0.0),
    "gravity_tilt": (0.0, 10.0, "deg", 0.0),
}
# Standard-deviation keys: (highest allowed, unit); 0 means off.
_STDS: dict[str, tuple[float, str]] = {
    "qpos_noise": (0.1, "rad"),
    "qvel_noise": (5.0, "rad/s"),
}
#: Allowed values of every recipe key: ``(low, high, unit)``.
RECIPE_LIMITS: dict[str, tuple[float, float, str]] = {
    **{k: (lo, hi, unit) for k, (lo, hi, unit, _) in _RANGES.items()},
    **{k: (0.0, hi, unit) for k, (hi, unit) in _STDS.items()},
}
#: The rule of every recipe key (the package's one config grammar, ``rx150_env.errors``).
RECIPE_RULES: dict[str, Any] = {
    **{k: Interval(lo, hi, unit) for k, (lo, hi, unit, _) in _RANGES.items()},
    **{k: Number(0.0, hi, unit=unit) for k, (hi, unit) in _STDS.items()},
}
_BASES = ("none", "default")
_SCALAR_KEYS = ("payload_mass", "command_delay", "gravity_tilt")
#: The ``MjModel`` fields ``DomainRandomizer.apply`` writes (``"opt.<name>"`` for ``MjOption``
#: fields): what a batched env copies into a world after applying its draw.
RANDOMIZED_FIELDS = (
    "actuator_gainprm",
    "actuator_biasprm",
    "dof_damping",
    "dof_frictionloss",
    "dof_armature",
    "body_mass",
    "body_inertia",
    "body_ipos",
    "body_iquat",
    "body_subtreemass",
    "actuator_delay",
    "opt.gravity",
)


@dataclass(frozen=True)
class RandomizationRecipe:
    """What varies per episode and over which range (uniform draws, independent per element).

    Ranges are ``(low, high)``; the defaults are the identity (nothing varies). Scales multiply
    the nominal model's value; ``calibration_offset`` is added to each arm joint's reading;
    the noise entries are standard deviations of zero-mean Gaussian noise added to every
    observation of the arm joints' positions and velocities.

    Attributes:
        servo_stiffness: Scale of each position servo's kp.
        servo_damping: Scale of each position servo's kv.
        joint_damping: Scale of each dof's passive damping.
        joint_frictionloss: Scale of each dof's dry friction.
        joint_armature: Scale of each dof's armature (reflected rotor inertia).
        link_mass: Scale of each body's mass and inertia.
        payload_mass: Point mass at the end-effector site (kg).
        calibration_offset: Offset added to each arm joint reading (rad).
        command_delay: Delay between a command and the servos acting on it (s).
        gravity_tilt: Tilt of the gravity vector, a base mounted off level (degrees).
        qpos_noise: Joint-position observation noise, standard deviation (rad).
        qvel_noise: Joint-velocity observation noise, standard deviation (rad/s).
    """

    servo_stiffness: tuple[float, float] = (1.0, 1.0)
    servo_damping: tuple[float, float] = (1.0, 1.0)
    joint_damping: tuple[float, float] = (1.0, 1.0)
    joint_frictionloss: tuple[float, float] = (1.0, 1.0)
    joint_armature: tuple[float, float] = (1.0, 1.0)
    link_mass: tuple[float, float] = (1.0, 1.0)
    payload_mass: tuple[float, float] = (0.0, 0.0)
    calibration_offset: tuple[float, float] = (0.0, 0.0)
    command_delay: tuple[float, float] = (0.0, 0.0)
    gravity_tilt: tuple[float, float] = (0.0, 0.0)
    qpos_noise: float = 0.0
    qvel_noise: float = 0.0

    def __post_init__(self) -> None:
        # Validate here too, so a recipe built directly is held to the same limits.
        check_attributes(self, RECIPE_RULES)

    @classmethod
    def from_mapping(
        cls, data: Mapping[str, Any], source: str = "randomize"
    ) -> RandomizationRecipe:
        """Build a recipe from a mapping of the attribute names.

        A key left out does not vary, unless ``base: default`` starts from ``DEFAULT_RECIPE``.
        A range is ``[low, high]`` or one number (fixed at that value).

        Raises:
            ConfigError: not a mapping, an unknown key, or a value outside its allowed range.
        """
        if not isinstance(data, Mapping):
            raise ConfigError(
                f"{source} must be a mapping of recipe keys; got {type(data).__name__}"
            )
        check_keys(data, [*RECIPE_LIMITS, "base"], source)
        base = check_choice(data.get("base", "none"), f"{source}.base", _BASES)
        start = DEFAULT_RECIPE if base == "default" else cls()
        values: dict[str, Any] = {}
        for key, value in data.items():
            if key == "base":
                continue
            values[key] = RECIPE_RULES[key](value, f"{source}.{key}", str)
        return replace(start, **values)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python form (lists for ranges), what ``from_mapping`` reads back."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @property
    def is_identity(self) -> bool:
        """True if nothing varies (every range is its identity point and no noise)."""
        return all(
            getattr(self, k) == (ident, ident) for k, (*_, ident) in _RANGES.items()
        ) and all(getattr(self, k) == 0.0 for k in _STDS)


#: The shipped recipe ("default"). Ranges and their sources: docs/randomization.md.
DEFAULT_RECIPE = RandomizationRecipe(
    servo_stiffness=(0.8, 1.2),
    servo_damping=(0.8, 1.2),
    joint_damping=(0.5, 2.0),
    joint_frictionloss=(0.5, 3.0),
    joint_armature=(0.8, 1.2),
    link_mass=(0.75, 1.1),
    payload_mass=(0.0, 0.1),
    calibration_offset=(-0.01, 0.01),
    command_delay=(0.0, 0.01),
    gravity_tilt=(0.0, 1.0),
    qpos_noise=0.001,
    qvel_noise=0.02,
)


def load_recipe(spec: Any) -> RandomizationRecipe | None:
    """Resolve the ``randomize=`` keyword into a recipe.

    Args:
        spec: ``None`` (no randomisation: returns ``None``), ``"default"``, a
            ``RandomizationRecipe``, a mapping (see ``RandomizationRecipe.from_mapping``) or the
            path of a YAML file holding such a mapping.

    Raises:
        ConfigError: an invalid recipe or an unrecognised value.
        LoadError: the file is missing, too large or not valid YAML.
    """
    if spec is None or isinstance(spec, RandomizationRecipe):
        return spec
    if isinstance(spec, str) and spec == "default":
        return DEFAULT_RECIPE
    if isinstance(spec, Mapping):
        return RandomizationRecipe.from_mapping(spec)
    if isinstance(spec, (str, Path)):
        path = Path(spec)
        if not path.is_file():
            raise ConfigError(
                f"randomize must be None, 'default', a mapping or an existing YAML file; "
                f"got {str(spec)!r}"
            )
        # The project's one YAML reader: bounded size, safe tags, bounded aliases and depth,
        # YAML 1.2 floats ("5e-3" is a number).
        data = load_yaml(path, "randomize recipe", MAX_RECIPE_BYTES)
        return RandomizationRecipe.from_mapping(data if data is not None else {}, source=str(path))
    raise ConfigError(
        f"randomize must be None, 'default', a mapping or a YAML path; got {type(spec).__name__}"
    )


def add_command_history(spec: mujoco.MjSpec, max_delay: float) -> None:
    """Give every actuator of ``spec`` a control history long enough for ``max_delay`` seconds.

    Call before ``spec.compile()``. The delay itself stays 0 (``DomainRandomizer.apply`` sets
    it per episode); at delay 0 the compiled model steps bit-identically to one without the
    buffer.

    Raises:
        ConfigError: ``max_delay`` outside the recipe's allowed range.
    """
    lo, hi, unit, _ = _RANGES["command_delay"]
    max_delay = check_number(max_delay, "max_delay", lo, hi, unit=unit)
    # The project's one rule for the history a delay needs (sim.delay.history_samples).
    nsample = history_samples(max_delay, spec.option.timestep)
    for actuator in spec.actuators:
        actuator.nsample = max(int(actuator.nsample), nsample)
        actuator.delay = 0.0


@dataclass(frozen=True)
class EpisodeDraw:
    """One episode's randomised values (arrays per servo, dof, body or arm joint).

    Attributes:
        servo_stiffness, servo_damping: (nu,) scales of kp and kv.
        joint_damping, joint_frictionloss, joint_armature: (nv,) scales.
        link_mass: (nbody - 1,) scales of every body but the world.
        payload_mass: Point mass at the end-effector site (kg).
        calibration_offset: (n_joints,) offsets added to the arm joint readings (rad).
        command_delay: Delay the servos see (s), a whole number of physics steps.
        gravity_tilt: Tilt of gravity from the model's direction (degrees).
        gravity_azimuth: World direction the tilted gravity leans towards (degrees from +x).
        qpos_noise, qvel_noise: Observation noise standard deviations of this episode.
    """

    servo_stiffness: NDArray
    servo_damping: NDArray
    joint_damping: NDArray
    joint_frictionloss: NDArray
    joint_armature: NDArray
    link_mass: NDArray
    payload_mass: float
    calibration_offset: NDArray
    command_delay: float
    gravity_tilt: float
    gravity_azimuth: float
    qpos_noise: float
    qvel_noise: float

    def as_dict(self) -> dict[str, Any]:
        """Plain Python (floats and lists), for ``info["randomization"]`` and JSON."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = v.tolist() if isinstance(v, np.ndarray) else float(v)
        return out


class DomainRandomizer:
    """Draws episodes of a recipe and writes them into one ``MjModel``.

    The model's current values are its nominal: build the randomiser after any identified
    parameters have been applied. ``apply`` always writes from the saved nominal arrays.

    Args:
        model: The model to randomise (modified in place by ``apply``).
        recipe: What varies.
        ee_site: Site where the payload hangs (its body carries the payload).
        n_joints: Arm joints whose readings get calibration offsets and noise (the first ones).

    Raises:
        ConfigError: the recipe needs a command delay (on top of the model's own) the model has
            no history buffer for, or
            the model lacks ``ee_site``.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        recipe: RandomizationRecipe,
        *,
        ee_site: str = "ee_gripper",
        n_joints: int = 5,
    ) -> None:
        self.model = model
        self.recipe = recipe
        self.n_joints = int(check_number(n_joints, "n_joints", 0, model.nq, integer=True))
        try:
            site = model.site(ee_site)
        except KeyError as exc:
            raise ConfigError(f"ee_site {ee_site!r} is not a site of the model") from exc
        self._dt = float(model.opt.timestep)
        # The drawn delay adds to the model's own (identified) delay: both must fit the history.
        self._steps0 = [self._ceil_steps(float(d)) for d in model.actuator_delay]
        max_steps = self._delay_steps(recipe.command_delay[1])
        if max_steps > 0:
            # Per actuator: its own delay plus the largest draw must fit its history.
            for a, k0 in enumerate(self._steps0):
                need, have = max_steps + k0, int(model.actuator_history[a, 0])
                if have < need:
                    raise ConfigError(
                        f"command_delay up to {recipe.command_delay[1]:g} s needs a control "
                        f"history of {need} samples on actuator {a}, the model has {have}: "
                        "compile it through add_command_history(spec, max_delay)"
                    )
        self._payload_body = int(site.bodyid[0])
        self._payload_pos = model.site_pos[site.id].copy()  # in the body frame
        # Nominal arrays: copies, so later writes into the model never reach them.
        self._gain0 = model.actuator_gainprm[:, 0].copy()
        self._bias1 = model.actuator_biasprm[:, 1].copy()
        self._bias2 = model.actuator_biasprm[:, 2].copy()
        self._damping0 = model.dof_damping.copy()
        self._friction0 = model.dof_frictionloss.copy()
        self._armature0 = model.dof_armature.copy()
        self._mass0 = model.body_mass.copy()
        self._inertia0 = model.body_inertia.copy()
        self._ipos0 = model.body_ipos.copy()
        self._iquat0 = model.body_iquat.copy()
        self._subtreemass0 = model.body_subtreemass.copy()
        self._delay0 = model.actuator_delay.copy()
        self._gravity0 = model.opt.gravity.copy()
        # Each body's ancestors (itself included), for the subtree masses.
        parents = model.body_parentid
        self._subtree = np.zeros((model.nbody, model.nbody))
        for b in range(model.nbody):
            a = b
            while True:
                self._subtree[a, b] = 1.0
                if a == 0:
                    break
                a = parents[a]
        nu, nv, nb = model.nu, model.nv, model.nbody - 1
        # Layout of the single uniform draw per episode: (key, count).
        self._layout = (
            ("servo_stiffness", nu),
            ("servo_damping", nu),
            ("joint_damping", nv),
            ("joint_frictionloss", nv),
            ("joint_armature", nv),
            ("link_mass", nb),
            ("payload_mass", 1),
            ("calibration_offset", self.n_joints),
            ("command_delay", 1),
            ("gravity_tilt", 1),
        )
        lows, highs = [], []
        for key, n in self._layout:
            lo, hi = getattr(recipe, key)
            lows.append(np.full(n, lo))
            highs.append(np.full(n, hi))
        self._low = np.concatenate(lows)
        self._span = np.concatenate(highs) - self._low
        self._ndraw = self._low.size + 1  # + the tilt's azimuth
        self.last_draw: EpisodeDraw | None = None

    def _delay_steps(self, delay: float) -> int:
        return int(round(delay / self._dt))

    def _ceil_steps(self, delay: float) -> int:
        # Whole steps a delay acts as (MuJoCo reads the history with a zero-order hold).
        return int(math.ceil(delay / self._dt - 1e-9))

    def sample(self, rng: np.random.Generator) -> EpisodeDraw:
        """Draw one episode's values (``self._ndraw`` uniforms from ``rng``, nothing else)."""
        u = rng.random(self._ndraw)
        v = self._low + self._span * u[:-1]
        parts: dict[str, Any] = {}
        i = 0
        for key, n in self._layout:
            parts[key] = float(v[i]) if key in _SCALAR_KEYS else v[i : i + n]
            i += n
        # Whole physics steps, at most the recipe's upper bound.
        steps = min(
            self._delay_steps(parts["command_delay"]),
            int(math.floor(self.recipe.command_delay[1] / self._dt + 1e-9)),
        )
        parts["command_delay"] = steps * self._dt
        return EpisodeDraw(
            **parts,
            gravity_azimuth=float(360.0 * u[-1]),
            qpos_noise=self.recipe.qpos_noise,
            qvel_noise=self.recipe.qvel_noise,
        )

    def apply(self, draw: EpisodeDraw) -> None:
        """Write ``draw`` into the model (from the nominal arrays; nothing accumulates).

        Writes exactly the fields ``RANDOMIZED_FIELDS`` names."""
        m = self.model
        m.actuator_gainprm[:, 0] = self._gain0 * draw.servo_stiffness
        m.actuator_biasprm[:, 1] = self._bias1 * draw.servo_stiffness
        m.actuator_biasprm[:, 2] = self._bias2 * draw.servo_damping
        m.dof_damping[:] = self._damping0 * draw.joint_damping
        m.dof_frictionloss[:] = self._friction0 * draw.joint_frictionloss
        m.dof_armature[:] = self._armature0 * draw.joint_armature
        mass = self._mass0.copy()
        mass[1:] *= draw.link_mass
        inertia = self._inertia0.copy()
        inertia[1:] *= draw.link_mass[:, None]
        m.body_ipos[:] = self._ipos0
        m.body_iquat[:] = self._iquat0
        if draw.payload_mass > 0.0:
            b = self._payload_body
            mass[b], m.body_ipos[b], m.body_iquat[b], inertia[b] = add_point_mass(
                mass[b],
                self._ipos0[b],
                self._iquat0[b],
                inertia[b],
                draw.payload_mass,
                self._payload_pos,
            )
        m.body_mass[:] = mass
        m.body_inertia[:] = inertia
        if draw.payload_mass > 0.0 or np.any(draw.link_mass != 1.0):
            m.body_subtreemass[:] = self._subtree @ mass
        else:
            m.body_subtreemass[:] = self._subtreemass0
        steps = self._delay_steps(draw.command_delay)
        # Added to the model's own delay. MuJoCo reads the history with a zero-order hold: a
        # delay of (k - 1/2) steps acts as exactly k steps and is safe from rounding either way.
        if steps == 0:
            m.actuator_delay[:] = self._delay0
        else:
            for a, k0 in enumerate(self._steps0):
                m.actuator_delay[a] = (k0 + steps - 0.5) * self._dt
        m.opt.gravity[:] = _tilt(self._gravity0, draw.gravity_tilt, draw.gravity_azimuth)
        self.last_draw = draw

    def reset(self, rng: np.random.Generator) -> dict[str, Any]:
        """Draw and apply one episode; returns the draw as plain Python."""
        draw = self.sample(rng)
        self.apply(draw)
        return draw.as_dict()

    def restore(self) -> None:
        """Put the nominal model back exactly."""
        m = self.model
        m.actuator_gainprm[:, 0] = self._gain0
        m.actuator_biasprm[:, 1] = self._bias1
        m.actuator_biasprm[:, 2] = self._bias2
        m.dof_damping[:] = self._damping0
        m.dof_frictionloss[:] = self._friction0
        m.dof_armature[:] = self._armature0
        m.body_mass[:] = self._mass0
        m.body_inertia[:] = self._inertia0
        m.body_ipos[:] = self._ipos0
        m.body_iquat[:] = self._iquat0
        m.body_subtreemass[:] = self._subtreemass0
        m.actuator_delay[:] = self._delay0
        m.opt.gravity[:] = self._gravity0
        self.last_draw = None

    def observe_joints(
        self, qpos: NDArray, qvel: NDArray, rng: np.random.Generator
    ) -> tuple[NDArray, NDArray]:
        """What the encoders report for the first ``n_joints`` joints: offsets plus noise.

        Returns new arrays (the inputs, the true state, are not modified). Draws from ``rng``
        only when the recipe has noise.
        """
        n = self.n_joints
        q = np.array(qpos[:n], dtype=np.float64)
        qd = np.array(qvel[:n], dtype=np.float64)
        offset = None if self.last_draw is None else self.last_draw.calibration_offset
        z = rng.standard_normal(2 * n) if self.has_noise else None
        corrupt_readings(q, qd, offset, self.recipe, z)
        return q, qd

    @property
    def has_noise(self) -> bool:
        """Whether the recipe adds encoder noise (then every reading draws from a generator)."""
        return self.recipe.qpos_noise > 0.0 or self.recipe.qvel_noise > 0.0


def corrupt_readings(
    q: NDArray, qd: NDArray, offset: NDArray | None, recipe: RandomizationRecipe, z: NDArray | None
) -> None:
    """Turn true joint angles and velocities into encoder readings, in place: calibration
    ``offset`` plus ``recipe``'s noise times the standard normals ``z``. One world ((n,) rows,
    ``z`` (2n,)) or many ((N, n), ``z`` (N, 2n)): the same float64 operations either way, so
    the batched env's readings equal the single env's bit for bit."""
    n = q.shape[-1]
    if offset is not None:
        q += offset
    if z is not None:
        q += recipe.qpos_noise * z[..., :n]
        qd += recipe.qvel_noise * z[..., n:]


def _tilt(gravity: NDArray, tilt_deg: float, azimuth_deg: float) -> NDArray:
    """``gravity`` tilted by ``tilt_deg`` towards the world direction ``azimuth_deg``.

    For gravity along -z the horizontal part then points at ``azimuth_deg``: the rotation axis
    is horizontal, 90 degrees before it.
    """
    if tilt_deg == 0.0:
        return gravity.copy()
    theta, phi = math.radians(tilt_deg), math.radians(azimuth_deg - 90.0)
    kx, ky = math.cos(phi), math.sin(phi)  # the horizontal rotation axis (kz = 0)
    gx, gy, gz = (float(v) for v in gravity)
    c, s = math.cos(theta), math.sin(theta)
    kg = (kx * gx + ky * gy) * (1.0 - c)
    # Rodrigues' rotation formula, k x g written out (scalar math: np.cross costs ~50 us).
    return np.array(
        [
            gx * c + ky * gz * s + kx * kg,
            gy * c - kx * gz * s + ky * kg,
            gz * c + (kx * gy - ky * gx) * s,
        ]
    )
