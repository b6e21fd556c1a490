"""N worlds of one MuJoCo model, stepped together on a thread pool (``mujoco.batch``).

``BatchPhysics`` is the array counterpart of one ``MjModel``/``MjData`` pair plus the
divergence check of ``RX150Robot.step``: servo targets in as an (N, nu) array, joint state out
as live (N, nq) / (N, nv) views, ``frame_skip`` physics steps per call, and a per-world flag
for a world whose physics diverged (MuJoCo's bad-state warnings, a non-finite or huge joint
velocity, or an error MuJoCo raised). It knows nothing about the RX150 or any task: the robot
and task layers over arrays (``rx150_env.envs.vector_env``) build on it.

Results are bit-identical to a loop over one ``MjData`` per world at any thread count
(``mujoco.batch`` loads each world's full integration state, warm start included, into an
``MjData`` and saves it back). A GPU backend (MuJoCo Warp) can stand behind the same methods.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
from mujoco.batch import Batch, SimulationError
from numpy.typing import ArrayLike, NDArray

from rx150_env.errors import ConfigError, check_number
from rx150_env.sim.model import sound_state, warning_counts

__all__ = ["BatchPhysics", "MAX_WORLDS", "usable_cores"]

#: Largest number of worlds one batch accepts (the RX150's state rows are ~1 kB each).
MAX_WORLDS = 65536


def usable_cores() -> int:
    """CPU cores this process may run on (its affinity mask, not the machine's core count)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def world_ids(ids: ArrayLike | None, num_worlds: int) -> NDArray[np.intp] | None:
    """``ids`` as a flat index array of worlds, checked to lie in ``[0, num_worlds)`` (None:
    all worlds). Every batch physics backend takes its world selections through it."""
    if ids is None:
        return None
    out = np.asarray(ids, dtype=np.intp).reshape(-1)
    if out.size and (out.min() < 0 or out.max() >= num_worlds):
        raise ConfigError(f"world ids must be in [0, {num_worlds - 1}]; got {out.tolist()}")
    return out


class BatchPhysics:
    """``num_worlds`` simulations of one model on ``nthread`` threads.

    Args:
        model: The model every world runs (the batch copies it; per-world fields through
            ``expand``).
        num_worlds: Number of worlds, 1 to ``MAX_WORLDS``.
        frame_skip: Physics steps per ``step`` call, 1 to 1000.
        nthread: Threads of the pool, 1 to 1024; ``None`` for the usable cores.

    Raises:
        ValueError: an argument out of its range (the message names it).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        num_worlds: int,
        frame_skip: int = 1,
        nthread: int | None = None,
    ) -> None:
        if not isinstance(model, mujoco.MjModel):
            raise ConfigError(f"model must be a mujoco.MjModel; got {type(model).__name__}")
        self.num_worlds = check_number(num_worlds, "num_worlds", 1, MAX_WORLDS, integer=True)
        self.frame_skip = check_number(frame_skip, "frame_skip", 1, 1000, integer=True)
        if nthread is None:
            nthread = usable_cores()
        self.nthread = check_number(nthread, "nthread", 1, 1024, integer=True)
        self.model = model
        self._batch = Batch(model, self.num_worlds, self.nthread)
        b = self._batch
        self.qpos: NDArray[np.float64] = b.bind("qpos")
        self.qvel: NDArray[np.float64] = b.bind("qvel")
        self.ctrl: NDArray[np.float64] = b.bind("ctrl")
        #: (N,) simulated time of each world (s), live.
        self.time: NDArray[np.float64] = b.bind("time")
        #: (N, nmocap, 3) mocap body positions (markers), live; None without mocap bodies.
        self.mocap_pos: NDArray[np.float64] | None = b.bind("mocap_pos") if model.nmocap else None
        #: (N, nhistory) actuator/sensor history (a command delay's buffer), live; None for a
        #: model without one.
        self.history: NDArray[np.float64] | None = b.bind("history") if model.nhistory else None
        self._warnings = b.warning  # (N, mjNWARNING, [lastinfo, number]), live
        self._all = np.arange(self.num_worlds)
        self._ok = np.ones(self.num_worlds, dtype=bool)
        self.last_error: dict[int, str] = {}
        b.reset()

    def _ids(self, ids: ArrayLike | None) -> NDArray[np.intp] | None:
        return world_ids(ids, self.num_worlds)

    def step(
        self,
        ctrl: ArrayLike | None = None,
        ids: ArrayLike | None = None,
        nstep: int | None = None,
    ) -> NDArray[np.bool_]:
        """Hold the servo targets for ``frame_skip`` physics steps in the worlds ``ids``.

        Args:
            ctrl: (n, nu) targets for the n worlds of the call (all worlds when ``ids`` is
                None), or None to keep ``self.ctrl`` as it is.
            ids: The worlds to step, or None for all.
            nstep: Physics steps (None: ``frame_skip``); a servo profile steps one at a time.

        Returns:
            (n,) bool: True where the world's physics stayed sound. A False world holds
            whatever MuJoCo left (it resets a world whose state went bad); restore it with
            ``reset``. ``last_error`` maps the worlds in which MuJoCo raised to its message.
        """
        sel = self._ids(ids)
        if ctrl is not None:
            if sel is None:
                self.ctrl[:] = ctrl
            else:
                self.ctrl[sel] = ctrl
        self.last_error = {}
        try:
            # Empty ids means no world (mujoco.batch reads None as all).
            if sel is None or sel.size:
                self._batch.step(sel, nstep=self.frame_skip if nstep is None else nstep)
        except SimulationError as exc:
            self.last_error = {int(i): self._batch.error(int(i)) for i in exc.ids}
        return self.step_health(sel)

    def step_health(self, ids: NDArray[np.intp] | None) -> NDArray[np.bool_]:
        """(n,) bool for the worlds ``ids`` (None: all): True where the physics is sound (no
        divergence warning since the reset, a finite state, no MuJoCo error in the last step)."""
        rows: slice | NDArray[np.intp] = slice(None) if ids is None else ids
        ok = sound_state(self._warnings[rows, :, 1], self.qvel[rows])  # as RX150Robot.step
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
        """Put the worlds ``ids`` at rest at ``qpos`` with targets ``ctrl``, as
        ``RX150Robot.reset`` does one (``mj_resetData``, the state, ``mj_forward``).

        Warning counters, time, velocities, activations and the solver's warm start of those
        worlds go back to zero (the history too, unless ``history`` is given).

        Args:
            ids: The worlds, or None for all.
            qpos: (n, nq) or (nq,) positions.
            ctrl: (n, nu) or (nu,) targets.
            history: (n, nhistory) or (nhistory,) history buffers, written before
                ``mj_forward`` (a delayed servo's force reads them), or None.
        """
        sel = self._ids(ids)
        if sel is not None and not sel.size:
            return
        self._batch.reset(sel, stage=mujoco.mjtStage.mjSTAGE_NONE)
        rows = slice(None) if sel is None else sel
        self.qpos[rows] = qpos
        self.qvel[rows] = 0.0
        self.ctrl[rows] = ctrl
        if history is not None:
            if self.history is None:
                raise ConfigError("history given, but the model has no history buffer")
            self.history[rows] = history
        self._batch.forward(sel)

    def warnings(self, world: int) -> dict[str, int]:
        """Nonzero MuJoCo warning counters of one world, by name (for error messages)."""
        return warning_counts(self._warnings[world, :, 1])

    def expand(self, name: str) -> NDArray:
        """Per-world values of a model field, (N, ...), live: write them to randomise each
        world (``mujoco.batch.Batch.expand``; call ``set_const`` after fields it derives from).
        """
        return self._batch.expand(name)

    def copy_model_fields(self, world: int, model: mujoco.MjModel, names: Sequence[str]) -> None:
        """Give world ``world`` the values of ``names`` from ``model`` (a model of the same
        layout, e.g. the single env's after its randomiser drew this world's parameters), so
        that the world runs what the single env with that draw runs.

        Args:
            world: The world.
            model: Source of the values.
            names: ``MjModel`` field names; ``"opt.<name>"`` for ``MjOption`` fields.
        """
        for name in names:
            source = (
                getattr(model.opt, name[4:]) if name.startswith("opt.") else getattr(model, name)
            )
            self.expand(name)[world] = source

    def set_const(self, ids: ArrayLike | None = None) -> None:
        """Recompute each world's derived constants after ``expand``'ed writes."""
        self._batch.set_const(self._ids(ids))

    def set_models(self, models: mujoco.MjModel | Sequence[mujoco.MjModel] | None) -> None:
        """Run world i on ``models[i]`` (models of the same layout, e.g. compiled from one
        spec with other parameters); None goes back to the batch's model."""
        self._batch.set_models(models)

    def get_data(self, world: int, data: mujoco.MjData | None = None) -> mujoco.MjData:
        """One world as an ``MjData`` (state, then ``mj_forward``): to render or inspect it."""
        d = self._batch.get_data(world, data)
        mujoco.mj_forward(self._batch.get_model(world), d)
        return d

    @property
    def batch(self) -> Any:
        """The underlying ``mujoco.batch.Batch`` (for fields this class does not wrap)."""
        return self._batch
