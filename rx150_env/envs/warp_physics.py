"""N worlds of one MuJoCo model on MuJoCo Warp (``mujoco_warp``): ``BatchPhysics``'s interface.

``WarpPhysics`` stands where ``BatchPhysics`` (``mujoco.batch`` on a thread pool) stands, with
the same methods and attributes, so the robot and task layers over arrays
(``BatchRobot``, ``rx150_env.envs.tasks.batched``) run unchanged on either: servo targets in as
an (N, nu) array, joint state out as (N, nq) / (N, nv) float64 NumPy arrays, ``frame_skip``
physics steps per call, resets of chosen worlds, per-world model fields (randomisation), a
per-world soundness flag.

How it differs from ``BatchPhysics`` (and why):

* **float32.** MuJoCo Warp computes in single precision. The host arrays (``qpos``, ``qvel``,
  ``ctrl``, ``time``, ``mocap_pos``, ``history``) are float64 mirrors of the device state:
  uploaded before each step, downloaded after it (on Warp's CPU device both are copies between
  two host buffers; on a GPU, one transfer each way per physics step). The host arrays are what
  counts between calls: a write to ``qpos[i]`` reaches the device at the next step, as a write
  to ``BatchPhysics.qpos`` does. ``time`` is kept on the host in float64, one ``+= timestep``
  per step as MuJoCo adds it, so clocks (the servo profile's) do not drift in float32.
* **All worlds step.** A kernel runs over every world; a call that steps only the worlds
  ``ids`` puts the others' state (warm start included) back afterwards.
* **Divergence.** MuJoCo Warp keeps no warning counters and resets nothing: a world is unsound
  where its state is non-finite or ``|qvel| >= STATE_LIMIT`` (as ``BatchPhysics``), or where
  its contacts or constraints overflowed the preallocated buffers (``last_error`` names it).
* **Per-world model fields** are those MuJoCo Warp batches (a leading ``*`` axis in
  ``mujoco_warp.Model``, and ``opt.gravity`` / ``opt.timestep``); any other field is refused
  by name. ``set_models`` (a different compiled model per world) is refused.

Kernels compile on first use (minutes on a CPU) into Warp's kernel cache; see ``warp_setup``.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rx150_env.envs.batch_physics import MAX_WORLDS, world_ids
from rx150_env.envs.warp_setup import import_warp
from rx150_env.errors import ConfigError, check_number
from rx150_env.sim.model import STATE_LIMIT

__all__ = ["WarpPhysics", "batched_model_fields"]

#: The MJWarp ``Option`` fields that may differ per world.
_OPT_BATCHED = ("opt.gravity", "opt.timestep")


def batched_model_fields() -> tuple[str, ...]:
    """Model field names MuJoCo Warp accepts per-world values for (``expand``)."""
    _, mjw = import_warp()
    names = [
        f.name
        for f in dataclasses.fields(mjw.Model)
        if getattr(f.type, "shape", ()) and f.type.shape[0] == "*"
    ]
    return (*sorted(names), *_OPT_BATCHED)


class WarpPhysics:
    """``num_worlds`` simulations of one model on a Warp device.

    Args:
        model: The model every world runs (copied to the device; per-world fields through
            ``expand``).
        num_worlds: Number of worlds, 1 to ``MAX_WORLDS``.
        frame_skip: Physics steps per ``step`` call, 1 to 1000.
        device: Warp device (``"cpu"``, ``"cuda"``, ``"cuda:0"``); None for Warp's default
            (the first GPU where there is one).
        nconmax: Contacts per world allocated (None: MuJoCo Warp's default for the model).
        njmax: Constraint rows per world allocated (None: MuJoCo Warp's default).
        graph: On a CUDA device, replay the ``frame_skip`` steps as one captured CUDA graph
            (fewer kernel launches); ignored on the CPU device.

    Raises:
        ValueError: an argument out of its range, or a model feature MuJoCo Warp lacks.
        ImportError: ``mujoco-warp`` missing or not of the installed MuJoCo's release.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        num_worlds: int,
        frame_skip: int = 1,
        device: str | None = None,
        nconmax: int | None = None,
        njmax: int | None = None,
        graph: bool = True,
    ) -> None:
        if not isinstance(model, mujoco.MjModel):
            raise ConfigError(f"model must be a mujoco.MjModel; got {type(model).__name__}")
        self.num_worlds = check_number(num_worlds, "num_worlds", 1, MAX_WORLDS, integer=True)
        self.frame_skip = check_number(frame_skip, "frame_skip", 1, 1000, integer=True)
        wp, mjw = import_warp()
        self._wp, self._mjw = wp, mjw
        try:
            self.device = wp.get_device(device)
        except (RuntimeError, ValueError) as exc:
            raise ConfigError(
                f"device must be a Warp device such as 'cpu' or 'cuda:0'; {exc}"
            ) from exc
        #: Threads: Warp's CPU device runs each kernel on one thread (a GPU: many).
        self.nthread = 1
        self.model = model
        n = self.num_worlds
        with wp.ScopedDevice(self.device):
            try:
                self._m = mjw.put_model(model)
            except NotImplementedError as exc:
                raise ConfigError(f"MuJoCo Warp cannot run this model: {exc}") from exc
            self._d = mjw.make_data(model, nworld=n, nconmax=nconmax, njmax=njmax)
            self._reset_mask = wp.zeros(n, dtype=bool)
        self._cpu = self.device.is_cpu
        self._graph_wanted = bool(graph) and self.device.is_cuda
        self._graph: Any = None
        self._timestep = np.full(n, model.opt.timestep)
        self.qpos: NDArray[np.float64] = np.tile(model.qpos0, (n, 1))
        self.qvel: NDArray[np.float64] = np.zeros((n, model.nv))
        self.ctrl: NDArray[np.float64] = np.zeros((n, model.nu))
        #: (N,) simulated time of each world (s), float64 on the host.
        self.time: NDArray[np.float64] = np.zeros(n)
        #: (N, nmocap, 3) mocap body positions; None without mocap bodies.
        self.mocap_pos: NDArray[np.float64] | None = (
            np.zeros((n, model.nmocap, 3)) if model.nmocap else None
        )  # the model's, from the device at the first reset
        #: (N, nhistory) actuator/sensor history; None for a model without one.
        self.history: NDArray[np.float64] | None = (
            np.zeros((n, model.nhistory)) if model.nhistory else None
        )
        # (host mirror, device array): state uploaded before and downloaded after each step.
        d = self._d
        self._state = [(self.qpos, d.qpos), (self.qvel, d.qvel)]
        if self.history is not None:
            self._state.append((self.history, d.history))
        self._inputs = [(self.ctrl, d.ctrl), (self.time, d.time)]
        if self.mocap_pos is not None:
            self._inputs.append((self.mocap_pos, d.mocap_pos))
        self._fields: dict[str, NDArray] = {}
        self._ok = np.ones(n, dtype=bool)
        self._all = np.arange(n)
        self.last_error: dict[int, str] = {}
        self.reset(None, model.qpos0, np.zeros(model.nu))

    # -- host <-> device ------------------------------------------------------------------
    def _view(self, arr: Any) -> NDArray:
        """A NumPy array of a device array: a view on the CPU device, a copy from a GPU."""
        out = arr.numpy()
        return out.reshape(arr.shape[0], -1) if out.ndim > 1 else out

    def _upload(self, host: NDArray, dev: Any) -> None:
        if self._cpu:
            self._view(dev)[...] = host.reshape(len(host), -1) if host.ndim > 1 else host
        else:
            dev.assign(self._wp.array(host.astype(np.float32), dtype=dev.dtype, device=self.device))

    def _download(self, host: NDArray, dev: Any, rows: slice | NDArray[np.intp]) -> None:
        src = self._view(dev)[rows]
        host[rows] = src.reshape(host[rows].shape)

    def _ids(self, ids: ArrayLike | None) -> NDArray[np.intp] | None:
        return world_ids(ids, self.num_worlds)

    # -- stepping -------------------------------------------------------------------------
    def _run(self, nstep: int) -> None:
        wp, mjw = self._wp, self._mjw
        if self._graph_wanted and nstep == self.frame_skip:
            if self._graph is None:
                try:
                    with wp.ScopedDevice(self.device), wp.ScopedCapture() as capture:
                        for _ in range(nstep):
                            mjw.step(self._m, self._d)
                    self._graph = capture.graph
                except Exception:  # noqa: BLE001 (a feature capture cannot take: run eagerly)
                    self._graph_wanted = False
                    self._run(nstep)
                    return
            wp.capture_launch(self._graph)
        else:
            with wp.ScopedDevice(self.device):
                for _ in range(nstep):
                    mjw.step(self._m, self._d)
        wp.synchronize_device(self.device)

    def step(
        self,
        ctrl: ArrayLike | None = None,
        ids: ArrayLike | None = None,
        nstep: int | None = None,
    ) -> NDArray[np.bool_]:
        """Hold the servo targets for ``frame_skip`` physics steps in the worlds ``ids``
        (``BatchPhysics.step``: same arguments and result)."""
        sel = self._ids(ids)
        if ctrl is not None:
            if sel is None:
                self.ctrl[:] = ctrl
            else:
                self.ctrl[sel] = ctrl
        self.last_error = {}
        if sel is not None and not sel.size:
            return np.ones(0, dtype=bool)
        nstep = self.frame_skip if nstep is None else nstep
        for host, dev in (*self._state, *self._inputs):
            self._upload(host, dev)
        keep = None
        if sel is not None and sel.size < self.num_worlds:
            keep = self._view(self._d.qacc_warmstart).copy()  # of the worlds left out
        self._d.overflow.zero_()
        clock = self.time.copy()
        if self.history is None:
            self._run(nstep)
            for _ in range(nstep):  # as MuJoCo adds the time step, in float64
                clock += self._timestep
        else:
            # A delay reads the history at time - delay, where a sample sits: the device's
            # float32 clock drifts off the samples within a few steps (and the read then
            # interpolates between two), so each step gets the float64 clock.
            for _ in range(nstep):
                self._upload(clock, self._d.time)
                self._run(1)
                clock += self._timestep
        rows: slice | NDArray[np.intp] = slice(None) if sel is None else sel
        self.time[rows] = clock[rows]
        for host, dev in self._state:
            self._download(host, dev, rows)
        if keep is not None:
            mask = np.ones(self.num_worlds, dtype=bool)
            mask[sel] = False
            warm = self._view(self._d.qacc_warmstart)
            warm[mask] = keep[mask]
            if not self._cpu:
                self._d.qacc_warmstart.assign(warm)
        overflow = self._view(self._d.overflow)[rows]
        if overflow.any():
            names = self._mjw.OverflowType
            for world in np.flatnonzero(overflow).tolist():
                w = int(self._all[rows][world])
                flags = [f.name for f in names if f.value and int(overflow[world]) & f.value]
                self.last_error[w] = (
                    f"MuJoCo Warp buffer overflow ({', '.join(flags)}): raise nconmax/njmax"
                )
        return self.step_health(sel)

    def step_health(self, ids: NDArray[np.intp] | None) -> NDArray[np.bool_]:
        """(n,) bool for the worlds ``ids`` (None: all): True where the state is finite with
        ``|qvel| < STATE_LIMIT`` and the last step overflowed no buffer."""
        rows: slice | NDArray[np.intp] = slice(None) if ids is None else ids
        # NaN fails the comparison too, so one reduction covers both.
        ok = np.abs(self.qvel[rows]).max(axis=1) < STATE_LIMIT
        ok &= np.isfinite(self.qpos[rows]).all(axis=1)
        if self.last_error:
            ok[np.isin(self._all[rows], list(self.last_error))] = False
        return ok

    def reset(
        self,
        ids: ArrayLike | None,
        qpos: ArrayLike,
        ctrl: ArrayLike,
        history: ArrayLike | None = None,
    ) -> None:
        """Put the worlds ``ids`` at rest at ``qpos`` with targets ``ctrl``
        (``BatchPhysics.reset``): MuJoCo Warp's ``reset_data`` of those worlds (time, warm
        start, activations, history, mocap to zero / the model's), then the state."""
        sel = self._ids(ids)
        if sel is not None and not sel.size:
            return
        rows: slice | NDArray[np.intp] = slice(None) if sel is None else sel
        mask = np.zeros(self.num_worlds, dtype=bool)
        mask[rows] = True
        self._reset_mask.assign(mask)
        for name, host in self._fields.items():  # the worlds' drawn parameters
            self._upload(host, self._field(name))
        with self._wp.ScopedDevice(self.device):
            self._mjw.reset_data(self._m, self._d, self._reset_mask)
        self.qpos[rows] = qpos
        self.qvel[rows] = 0.0
        self.ctrl[rows] = ctrl
        self.time[rows] = 0.0
        if self.mocap_pos is not None:
            self._download(self.mocap_pos, self._d.mocap_pos, rows)
        if self.history is not None:
            self.history[rows] = 0.0 if history is None else history
        elif history is not None:
            raise ConfigError("history given, but the model has no history buffer")

    def warnings(self, world: int) -> dict[str, int]:
        """MuJoCo Warp keeps no warning counters: always empty (``BatchPhysics.warnings``)."""
        check_number(world, "world", 0, self.num_worlds - 1, integer=True)
        return {}

    # -- per-world model fields -----------------------------------------------------------
    def _field(self, name: str) -> Any:
        if name.startswith("opt."):
            return getattr(self._m.opt, name[4:])
        return getattr(self._m, name)

    def expand(self, name: str) -> NDArray:
        """Per-world values of a model field, (N, ...), float64 on the host: write them to
        randomise each world; they reach the device at the next ``reset`` (of any world).

        Raises:
            ValueError: ``name`` is a field MuJoCo Warp has no per-world values for.
        """
        if name in self._fields:
            return self._fields[name]
        allowed = batched_model_fields()
        if name not in allowed:
            raise ConfigError(
                f"MuJoCo Warp has no per-world values of the model field {name!r}; fields it "
                f"batches: {', '.join(allowed)}"
            )
        source = (
            getattr(self.model.opt, name[4:])
            if name.startswith("opt.")
            else getattr(self.model, name)
        )
        host = np.tile(
            np.asarray(source, dtype=np.float64), (self.num_worlds,) + (1,) * np.ndim(source)
        )
        old = self._field(name)
        dev = self._wp.array(host.astype(np.float32), dtype=old.dtype, device=self.device)
        if name.startswith("opt."):
            setattr(self._m.opt, name[4:], dev)
        else:
            setattr(self._m, name, dev)
        if name == "opt.timestep":
            self._timestep = host  # the host clock follows each world's step
        self._fields[name] = host
        self._graph = None  # a captured graph holds the old arrays
        return host

    def copy_model_fields(self, world: int, model: mujoco.MjModel, names: Sequence[str]) -> None:
        """Give world ``world`` the values of ``names`` from ``model`` (``BatchPhysics``)."""
        for name in names:
            source = (
                getattr(model.opt, name[4:]) if name.startswith("opt.") else getattr(model, name)
            )
            self.expand(name)[world] = source

    def set_const(self, ids: ArrayLike | None = None) -> None:
        """Upload the ``expand``'ed fields and recompute the derived constants of every world
        (MuJoCo Warp's ``set_const`` runs over all worlds; ``ids`` is checked only)."""
        self._ids(ids)
        for name, host in self._fields.items():
            self._upload(host, self._field(name))
        with self._wp.ScopedDevice(self.device):
            self._mjw.set_const(self._m, self._d)

    def set_models(self, models: Any) -> None:
        """Refused: MuJoCo Warp runs one compiled model; vary fields with ``expand``."""
        raise ConfigError(
            "set_models is not supported by the warp backend (MuJoCo Warp runs one compiled "
            "model); give worlds their own values of batched fields with expand(name)"
        )

    def get_data(self, world: int, data: mujoco.MjData | None = None) -> mujoco.MjData:
        """One world as a C ``MjData`` (its state and per-world fields, then ``mj_forward``):
        to render or inspect it."""
        check_number(world, "world", 0, self.num_worlds - 1, integer=True)
        m = self.model
        if self._fields:
            m = copy.copy(self.model)
            for name, host in self._fields.items():
                target = m.opt if name.startswith("opt.") else m
                getattr(target, name.split(".")[-1])[...] = host[world]
        d = mujoco.MjData(m) if data is None else data
        d.qpos[:] = self.qpos[world]
        d.qvel[:] = self.qvel[world]
        d.ctrl[:] = self.ctrl[world]
        d.time = float(self.time[world])
        if self.mocap_pos is not None:
            d.mocap_pos[:] = self.mocap_pos[world]
        mujoco.mj_forward(m, d)
        return d

    def device_state(self) -> dict[str, Any]:
        """The device arrays (``mujoco_warp.Data`` fields, float32, shape (N, ...)) of the
        state after the last step: ``qpos``, ``qvel``, ``ctrl``, ``xpos``, ``sensordata``,
        without copies (a GPU trainer can read them through ``warp.to_torch``). The host
        arrays are the authoritative state between calls."""
        d = self._d
        return {
            "qpos": d.qpos,
            "qvel": d.qvel,
            "ctrl": d.ctrl,
            "xpos": d.xpos,
            "sensordata": d.sensordata,
        }

    def device_tensors(self) -> dict[str, Any]:
        """``device_state`` as torch tensors on the device, without copies
        (``warp.to_torch``)."""
        return {k: self._wp.to_torch(v) for k, v in self.device_state().items()}

    @property
    def batch(self) -> Any:
        """The MuJoCo Warp ``(Model, Data)`` pair (for fields this class does not wrap)."""
        return self._m, self._d
