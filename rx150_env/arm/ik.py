"""Closed-form inverse kinematics for the RX150's five joints.

A 5-joint arm can place its ``ee_gripper`` point anywhere in its workspace, but not with an
arbitrary orientation: yaw is forced to the waist angle and only the gripper *pitch* is free
(plus the wrist roll, which does not move the point). The report's solver fixed the orientation
and so missed waypoint 2. Here the pitch is chosen per target:

1. waist from ``atan2(y, x)`` (or the opposite azimuth, reaching back over the shoulder);
2. for a given pitch, the wrist point follows, and a planar two-link solve (elbow up or down)
   gives shoulder and elbow; wrist_angle closes the pitch.
3. With ``pitch=None`` the pitch is the one nearest to ``q_guess``'s pitch among those that keep
   every joint inside its limits: the preferred pitch itself, else the nearest end of a feasible
   interval (each end is a closed-form circle intersection, see ``_boundary_pitches``; they are
   tested nearest first). Along a path, warm-starting from the previous solution therefore
   keeps the pitch constant while it stays feasible.

Pitch is ``shoulder + elbow + wrist_angle`` in the robot's convention (positive tips the gripper
down, 0 is horizontal). Pure NumPy and vectorised over targets; ``solve_ik`` runs the same
algorithm in scalar math (tens of microseconds, where NumPy's per-call overhead would cost
hundreds).

An unreachable target fails fast (``success`` False, the stretched arm's position error); the
nearest reachable point is an explicit, slow search (``nearest=True``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rx150_env.arm.kinematics import ARM_JOINT_LIMITS, RX150_DH, ee_position, ee_position_single
from rx150_env.errors import ConfigError

__all__ = ["IKResult", "solve_ik", "solve_ik_batch", "SUCCESS_TOLERANCE_M", "max_reach"]

#: A solution counts as exact when FK lands this close to the target.
SUCCESS_TOLERANCE_M = 1e-9

_D1 = RX150_DH.d[0]
_A2 = RX150_DH.a[1]
_A3 = RX150_DH.a[2]
_D5 = RX150_DH.d[4]
_BETA0 = float(np.arctan2(0.15, 0.05))  # upper-arm angle above horizontal at shoulder = 0
_LO = ARM_JOINT_LIMITS[:, 0]
_HI = ARM_JOINT_LIMITS[:, 1]
_LO_F = tuple(float(v) for v in _LO)
_HI_F = tuple(float(v) for v in _HI)
# Pitches reachable by shoulder + elbow + wrist_angle within their limits.
_PITCH_MIN = float(_LO[1:4].sum())
_PITCH_MAX = float(_HI[1:4].sum())
_LIMIT_SLACK = 1e-12
_FALLBACK_GRID = np.linspace(-np.pi, np.pi, 73)
_TEST_ALL_BELOW = 4096  # candidates: below this many left, test them in one go
_TIE_M = 1e-12  # m: stretched answers closer than this are equally near
_NUDGE = 1e-9  # rad inside an interval end: FK stays exact, joints stay inside the limits
# Branches: (waist reaches back over the shoulder?, elbow sign). Elbow sign -1 is "elbow up",
# the arm's natural configuration (elbow = 0 lies on it).
_BRANCHES = ((False, -1.0), (False, 1.0), (True, -1.0), (True, 1.0))
# Without a guess the branches are taken in this order (the penalty dwarfs any pitch distance).
_BRANCH_PENALTY = np.array([0.0, 100.0, 200.0, 300.0])
_BRANCH_PENALTY_F = tuple(float(v) for v in _BRANCH_PENALTY)


def max_reach() -> float:
    """Distance (m) from the shoulder axis to the farthest ee_gripper point."""
    return _A2 + _A3 + _D5


@dataclass(frozen=True)
class IKResult:
    """Inverse kinematics answer (fields gain a leading N dimension from ``solve_ik_batch``).

    Attributes:
        q: Joint angles (..., 5) inside the limits (rad). For a target no branch reaches:
            by default the arm stretched toward it (at the requested pitch, or pointing from
            the shoulder at the target), joints clipped to their limits, the branch landing
            nearest; with ``nearest=True`` the joints whose end effector lands nearest the
            target (a search, about 0.2 s per target).
        success: True where FK of ``q`` lies within ``SUCCESS_TOLERANCE_M`` of the target.
        position_error: Distance (m) from FK of ``q`` to the target.
        pitch: Gripper pitch of ``q`` (rad), shoulder + elbow + wrist_angle.
    """

    q: NDArray[np.float64]
    success: NDArray[np.bool_] | bool
    position_error: NDArray[np.float64] | float
    pitch: NDArray[np.float64] | float


def _as_float(value: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        raw = np.asarray(value)
    except ValueError as exc:  # ragged nesting
        raise ConfigError(f"{name} must be numeric; got {value!r}") from exc
    if raw.dtype.kind not in "biuf":
        raise ConfigError(f"{name} must be numeric; got {value!r}")
    return raw.astype(np.float64)


def _per_target(value: ArrayLike, name: str, n: int) -> NDArray[np.float64]:
    """A scalar or (N,) argument as a finite (N,) array."""
    arr = _as_float(value, name)
    if arr.shape not in ((), (n,)):
        raise ConfigError(f"{name} must be a scalar or have shape ({n},); got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite (rad)")
    return np.broadcast_to(arr, (n,))


def _scalar(value: Any, name: str) -> float:
    # The per-step path: plain floats skip the array machinery.
    if isinstance(value, (float, int)) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    return float(_per_target(value, name, 1)[0])


def _as_positions(position: ArrayLike, name: str) -> NDArray[np.float64]:
    p = _as_float(position, name)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ConfigError(f"{name} must have shape (N, 3) (x, y, z in metres); got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ConfigError(f"{name} contains NaN or inf")
    return p


def _planar(
    r: NDArray, h: NDArray, pitch: NDArray, elbow: float
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Shoulder, elbow, wrist_angle placing the ee point at (r, h) in the arm plane.

    Returns the three joints and a boolean "reachable at this pitch". Broadcasts.
    """
    rw = r - _D5 * np.cos(pitch)
    hw = h + _D5 * np.sin(pitch)
    c = (rw * rw + hw * hw - _A2 * _A2 - _A3 * _A3) / (2.0 * _A2 * _A3)
    reachable = np.abs(c) <= 1.0
    gamma = elbow * np.arccos(np.clip(c, -1.0, 1.0))
    alpha1 = np.arctan2(hw, rw) - np.arctan2(_A3 * np.sin(gamma), _A2 + _A3 * np.cos(gamma))
    q2 = np.mod(_BETA0 - alpha1 + np.pi, 2.0 * np.pi) - np.pi
    q3 = -gamma - _BETA0
    q4 = pitch - q2 - q3
    return q2, q3, q4, reachable


def _feasible(r: NDArray, h: NDArray, pitch: NDArray, elbow: float) -> NDArray[np.bool_]:
    q2, q3, q4, ok = _planar(r, h, pitch, elbow)
    for q, j in ((q2, 1), (q3, 2), (q4, 3)):
        ok &= (q >= _LO[j] - _LIMIT_SLACK) & (q <= _HI[j] + _LIMIT_SLACK)
    return ok


def _circle_roots(tx: NDArray, ty: NDArray, k: NDArray, out: NDArray) -> None:
    """The two angles a with tx cos(a) + ty sin(a) = k (NaN where none exists), negated,
    written to ``out`` (..., 2 K): the K "+" roots, then the K "-" roots."""
    rho = np.hypot(tx, ty)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.arccos(np.where(np.abs(k) <= rho, k / rho, np.nan))
    base = np.arctan2(ty, tx)
    n = c.shape[-1]
    np.subtract(-base, c, out=out[:, :n])
    np.add(-base, c, out=out[:, n:])


# Reach / elbow limits as circles of the wrist point: |W|^2 = D^2 at full stretch and at both
# elbow limits. (The folded arm, elbow angle pi, lies beyond both elbow limits.)
_GAMMA_LIMITS = np.array([0.0, -_LO[2] - _BETA0, -_HI[2] - _BETA0])
_REACH_D2_ARR = _A2 * _A2 + _A3 * _A3 + 2 * _A2 * _A3 * np.cos(_GAMMA_LIMITS)
_SHOULDER_ANG = _BETA0 - ARM_JOINT_LIMITS[1]
_ELBOW_X, _ELBOW_Y = _A2 * np.cos(_SHOULDER_ANG), _A2 * np.sin(_SHOULDER_ANG)
_WRIST_CX = _A3 * np.cos(ARM_JOINT_LIMITS[3]) + _D5
_WRIST_CY = _A3 * np.sin(ARM_JOINT_LIMITS[3])
_WRIST_ELL, _WRIST_CHI = np.hypot(_WRIST_CX, _WRIST_CY), np.arctan2(_WRIST_CY, _WRIST_CX)
_NUM_ROOTS = 2 * (_GAMMA_LIMITS.size + 2 + 2)


def _boundary_pitches(r: NDArray, h: NDArray) -> NDArray:
    """Every pitch at which some constraint becomes active, shape (N, K), NaN-padded.

    The feasible pitches form intervals whose ends are where the wrist point hits the reach
    limits or a joint hits a limit; each of those is a closed-form circle intersection in the
    arm plane, independent of the elbow branch:
      * |wrist| = D (reach limits, elbow limits): the wrist W = T - d5 u(p) lies on a circle;
      * shoulder at a limit fixes the elbow E, so |T - E - d5 u(p)| = a3;
      * wrist_angle at a limit makes forearm + gripper one rigid link of fixed length.
    Here u(p) = (cos p, -sin p), so T . u = r cos(-p) + h sin(-p).
    """
    m = r.size
    out = np.empty((m, 2 * _NUM_ROOTS))
    r, h = r[:, None], h[:, None]
    rr = r * r + h * h
    # Reach / elbow limits: |T - d5 u|^2 = D^2  =>  T . u = (rho^2 + d5^2 - D^2) / (2 d5).
    n1 = 2 * _GAMMA_LIMITS.size
    _circle_roots(r, h, (rr + _D5 * _D5 - _REACH_D2_ARR) / (2 * _D5), out[:, :n1])
    # Shoulder limits: elbow fixed at E, |(T - E) - d5 u|^2 = a3^2.
    tx, ty = r - _ELBOW_X, h - _ELBOW_Y
    k = (tx * tx + ty * ty + _D5 * _D5 - _A3 * _A3) / (2 * _D5)
    _circle_roots(tx, ty, k, out[:, n1 : n1 + 4])
    # Wrist_angle limits: elbow-to-ee vector is R(-p) c, |c| = l at angle chi.
    k = (rr + _WRIST_ELL * _WRIST_ELL - _A2 * _A2) / (2 * _WRIST_ELL)
    wrist = out[:, n1 + 4 : _NUM_ROOTS]
    _circle_roots(r, h, k, wrist)
    wrist += np.concatenate([_WRIST_CHI, _WRIST_CHI])
    # Into [-pi, pi): every root lies within 3 pi of 0, so one turn at most (np.mod is ten
    # times slower here, on the NaNs of the void roots).
    base = out[:, :_NUM_ROOTS]
    base[base >= np.pi] -= 2 * np.pi
    base[base < -np.pi] += 2 * np.pi
    # The same direction as a pitch 2 pi away is a different (wrist) configuration. The pitch
    # range (-5.38 to 5.55 rad) is shorter than 4 pi, so each root has at most one such twin.
    out[:, _NUM_ROOTS:] = np.where(
        base < _PITCH_MAX - 2 * np.pi, base + 2 * np.pi, base - 2 * np.pi
    )
    return out


def _nearest_feasible_pitch(
    r: NDArray,
    h: NDArray,
    p0: NDArray,
    elbow: float,
    bounds: NDArray,
    p0_failed: NDArray[np.bool_] | None = None,
) -> tuple[NDArray, NDArray[np.bool_]]:
    """Per target, the feasible pitch nearest to p0: p0 itself or an interval end.

    ``p0_failed`` marks targets where p0 is already known to be infeasible (not retested).
    """
    m = r.size
    pitch = p0.copy()
    found = np.zeros(m, dtype=bool)
    if m * (1 + bounds.shape[1]) <= _TEST_ALL_BELOW:
        # Small batches: one vectorised test of every live candidate beats ~30 rounds.
        # Nudge each end away from p0, into the interval it may bound; p0 itself comes first
        # so that it wins whenever it is feasible.
        cand = np.empty((m, 1 + bounds.shape[1]))
        cand[:, 0] = p0
        cand[:, 1:] = bounds + _NUDGE * np.sign(bounds - p0[:, None])
        # Void candidates (no circle intersection: NaN) and those outside the pitch range the
        # three pitch joints can sum to never win.
        dist = np.abs(cand - p0[:, None])
        dist[~((cand >= _PITCH_MIN) & (cand <= _PITCH_MAX))] = np.inf
        if p0_failed is not None:
            dist[p0_failed, 0] = np.inf
        rows, cols = np.nonzero(np.isfinite(dist))
        ok = np.zeros(dist.shape, dtype=bool)
        ok[rows, cols] = _feasible(r[rows], h[rows], cand[rows, cols], elbow)
        d = np.where(ok, dist, np.inf)
        k = np.argmin(d, axis=1)
        hit = np.isfinite(d[np.arange(m), k])
        pitch[hit] = cand[hit, k[hit]]
        found[hit] = True
        return pitch, found
    # Large batches: p0 first, then the interval ends nearest first, one per target per round,
    # until each target has a feasible one or none left. Most settle within three rounds, so
    # few of the ~30 ends are tested. The ends are ordered by their own distance to p0 (the
    # nudge adds 1e-9 to every distance) and nudged only when tested; the stable sort keeps
    # ties in column order, as an argmin over all feasible candidates would.
    first = np.flatnonzero((p0 >= _PITCH_MIN) & (p0 <= _PITCH_MAX))
    if p0_failed is not None:
        first = first[~p0_failed[first]]
    found[first[_feasible(r[first], h[first], p0[first], elbow)]] = True
    active = np.flatnonzero(~found)
    ends = bounds[active]
    dist = np.abs(ends - p0[active, None])
    dist[~((ends >= _PITCH_MIN - 2 * _NUDGE) & (ends <= _PITCH_MAX + 2 * _NUDGE))] = np.inf
    order = np.argsort(dist, axis=1, kind="stable")
    idx = np.arange(active.size)
    for j in range(dist.shape[1]):
        k = order[idx, j]
        live = np.isfinite(dist[idx, k])
        idx, k = idx[live], k[live]  # the rest have no candidate left
        if idx.size == 0:
            break
        rows = active[idx]
        b = ends[idx, k]
        c = b + _NUDGE * np.sign(b - p0[rows])
        ok = (c >= _PITCH_MIN) & (c <= _PITCH_MAX)
        ok &= _feasible(r[rows], h[rows], c, elbow)
        pitch[rows[ok]] = c[ok]
        found[rows[ok]] = True
        idx = idx[~ok]
    return pitch, found
    order = np.argsort(dist, axis=1, kind="stable")
    active = np.arange(m)
    for j in range(dist.shape[1]):
        k = order[active, j]
        live = np.isfinite(dist[active, k])
        active, k = active[live], k[live]  # the rest have no candidate left
        if active.size == 0:
            break
        c = cand[active, k]
        ok = _feasible(r[active], h[active], c, elbow)
        pitch[active[ok]] = c[ok]
        found[active[ok]] = True
        active = active[~ok]
    return pitch, found


def _stretched(
    rho: NDArray, h: NDArray, az: NDArray, pitch: NDArray | None, target: NDArray
) -> NDArray:
    """For targets no branch reaches, the cheap answer: on each waist/elbow branch the arm at
    the given pitch (free pitch: pointing from the shoulder at the target), its wrist pulled
    onto the reachable annulus and its joints clipped to the limits; the branch landing
    nearest wins. Exact along a ray the stretched arm can point along, an upper bound on the
    distance to the workspace elsewhere (``nearest=True`` searches)."""
    m = rho.size
    best_q = np.zeros((m, 5))
    best_err = np.full(m, np.inf)
    for back, elbow in _BRANCHES:
        q1 = np.where(az > 0, az - np.pi, az + np.pi) if back else az
        r = -rho if back else rho
        pb = -np.arctan2(h, r) if pitch is None else pitch
        q = np.empty((m, 5))
        q[:, 0] = q1
        q[:, 1], q[:, 2], q[:, 3], _ = _planar(r, h, pb, elbow)
        q[:, 4] = 0.0
        np.clip(q, _LO, _HI, out=q)
        err = np.linalg.norm(ee_position(q) - target, axis=1)
        # Mirror configurations can land equally near: the earlier branch keeps a tie.
        better = err < best_err - _TIE_M
        best_q[better] = q[better]
        best_err[better] = err[better]
    return best_q


def _closest_reachable(
    rho: NDArray, h: NDArray, az: NDArray, pitch: NDArray | None, target: NDArray
) -> NDArray:
    """For targets no branch reaches: joints (inside the limits) whose end effector lands
    nearest, searched over the stretched-arm pitch and a pitch grid, both waist directions,
    with the wrist point pulled back onto the reachable annulus."""
    m = rho.size
    if pitch is None:
        pitches = np.concatenate(
            [
                -np.arctan2(h, rho)[:, None],
                np.broadcast_to(_FALLBACK_GRID, (m, _FALLBACK_GRID.size)),
            ],
            axis=1,
        )
    else:
        pitches = pitch[:, None]
    best_q = np.zeros((m, 5))
    best_err = np.full(m, np.inf)
    for back, elbow in _BRANCHES:
        q1 = np.where(az > 0, az - np.pi, az + np.pi) if back else az
        r = -rho if back else rho
        q2, q3, q4, _ = _planar(r[:, None], h[:, None], pitches, elbow)
        q = np.zeros(pitches.shape + (5,))
        q[..., 0] = q1[:, None]
        q[..., 1], q[..., 2], q[..., 3] = q2, q3, q4
        q = np.clip(q, _LO, _HI)
        err = np.linalg.norm(ee_position(q) - target[:, None, :], axis=-1)
        k = np.argmin(err, axis=1)
        rows = np.arange(m)
        better = err[rows, k] < best_err
        best_q[better] = q[rows, k][better]
        best_err[better] = err[rows, k][better]
    # A requested pitch is kept: only the free-pitch answer is polished.
    return _refine_nearest(best_q, target) if pitch is None else best_q


def _refine_nearest(q: NDArray, target: NDArray, iters: int = 100) -> NDArray:
    """Projected Levenberg-Marquardt on the DH position: the grid answer, polished to the
    locally nearest point with the joints clipped to their limits (waist to wrist_angle)."""
    q = q.copy()
    err = np.linalg.norm(ee_position(q) - target, axis=1)
    lam = np.full(q.shape[0], 1e-3)
    eps = 1e-7
    for _ in range(iters):
        p0 = ee_position(q)
        jac = np.empty((q.shape[0], 3, 4))
        for j in range(4):
            dq = q.copy()
            dq[:, j] += eps
            jac[:, :, j] = (ee_position(dq) - p0) / eps
        res = target - p0
        # Active set: a joint at a limit that the descent direction pushes further out is
        # frozen for this step, so the others keep improving instead of stalling.
        grad = np.einsum("nij,ni->nj", jac, res)
        at_lo = (q[:, :4] <= _LO[:4] + 1e-12) & (grad < 0)
        at_hi = (q[:, :4] >= _HI[:4] - 1e-12) & (grad > 0)
        jac = np.where((at_lo | at_hi)[:, None, :], 0.0, jac)
        jtj = np.einsum("nij,nik->njk", jac, jac) + lam[:, None, None] * np.eye(4)
        step = np.linalg.solve(jtj, np.einsum("nij,ni->nj", jac, res)[..., None])[..., 0]
        trial = q.copy()
        trial[:, :4] = np.clip(q[:, :4] + step, _LO[:4], _HI[:4])
        e_trial = np.linalg.norm(ee_position(trial) - target, axis=1)
        ok = e_trial < err
        q[ok], err[ok] = trial[ok], e_trial[ok]
        lam = np.clip(np.where(ok, lam * 0.3, lam * 10.0), 1e-8, 1e8)
    return q


def _preferred_branch(q1_all: NDArray, guess: NDArray | None) -> NDArray[np.intp]:
    """Index into _BRANCHES per target: the guess's own branch, else forward and elbow up."""
    n = q1_all.shape[1]
    if guess is None:
        return np.zeros(n, dtype=np.intp)
    back = _wrap_distance(q1_all[2], guess[:, 0]) < _wrap_distance(q1_all[0], guess[:, 0])
    elbow_down = -guess[:, 2] - _BETA0 > 0.0
    return (2 * back + elbow_down).astype(np.intp)


def _wrap_distance(a: NDArray, b: NDArray) -> NDArray:
    return np.abs(np.mod(a - b + np.pi, 2.0 * np.pi) - np.pi)


def _bounds_for(
    cache: dict[bool, tuple[NDArray, NDArray]], back: bool, rows: NDArray, r: NDArray, h: NDArray
) -> NDArray:
    """``_boundary_pitches`` of ``rows`` (sorted), computed once per waist direction: the
    elbow branches of one direction share them, and later rows are a subset of earlier."""
    if back not in cache:
        cache[back] = (rows, _boundary_pitches(r[rows], h[rows]))
    cached_rows, bounds = cache[back]
    if rows.size == cached_rows.size:
        return bounds
    return bounds[np.searchsorted(cached_rows, rows)]


def solve_ik_batch(
    positions: ArrayLike,
    pitch: float | ArrayLike | None = None,
    roll: float | ArrayLike = 0.0,
    q_guess: ArrayLike | None = None,
    nearest: bool = False,
) -> IKResult:
    """Vectorised inverse kinematics for N target positions.

    Args:
        positions: Targets (N, 3) in the base frame (m).
        pitch: Gripper pitch (rad), scalar or (N,). ``None`` picks, per target, the feasible
            pitch nearest to ``q_guess``'s (or to 0 without a guess).
        roll: wrist_rotate angle (rad), scalar or (N,); clipped to its limits.
        q_guess: Joint angles (5,) or (N, 5) to stay near: decides the pitch preference and,
            among the waist/elbow branches that reach, the one nearest to it wins.
        nearest: What to return for a target no branch reaches (``success`` False either
            way). False (default, fast): the arm stretched toward it (see ``IKResult.q``).
            True: search for the nearest reachable point (about 0.2 s per such target).

    Returns:
        IKResult with fields of leading dimension N.

    Raises:
        ConfigError (a ValueError): bad shapes or non-finite inputs.
    """
    p = _as_positions(positions, "positions")
    n = p.shape[0]
    if q_guess is not None:
        guess = _as_float(q_guess, "q_guess")
        if guess.shape not in ((5,), (n, 5)) or not np.all(np.isfinite(guess)):
            raise ConfigError(
                f"q_guess must be finite with shape (5,) or ({n}, 5); got {guess.shape}"
            )
        guess = np.broadcast_to(guess, (n, 5))
        p_pref = guess[:, 1:4].sum(axis=1)
    else:
        guess = None
        p_pref = np.zeros(n)
    fixed_pitch = pitch is not None
    if fixed_pitch:
        pitch_arr = _per_target(pitch, "pitch", n).copy()
    roll_arr = _per_target(roll, "roll", n)

    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    rho = np.hypot(x, y)
    az = np.arctan2(y, x)
    if guess is not None:
        # On the z axis the azimuth is arbitrary: keep the guessed waist.
        az = np.where(rho < 1e-12, guess[:, 0], az)
    h = z - _D1

    n_br = len(_BRANCHES)
    idx = np.arange(n)
    q1_all = np.empty((n_br, n))
    r_all = np.empty((n_br, n))
    for b, (back, _) in enumerate(_BRANCHES):
        q1_all[b] = np.where(az > 0, az - np.pi, az + np.pi) if back else az
        r_all[b] = -rho if back else rho
    waist_ok = (q1_all >= _LO[0]) & (q1_all <= _HI[0])
    elbows = np.array([elbow for _, elbow in _BRANCHES])
    pitch_all = np.broadcast_to(pitch_arr if fixed_pitch else p_pref, (n_br, n)).copy()
    ok_all = np.zeros((n_br, n), dtype=bool)
    if fixed_pitch:
        for b, (_, elbow) in enumerate(_BRANCHES):
            ok_all[b] = _feasible(r_all[b], h, pitch_arr, elbow) & waist_ok[b]
    else:
        # The preferred pitch on the preferred branch settles most targets; where it fails,
        # search every branch's feasible pitches (exact interval ends) for the nearest one.
        pref = _preferred_branch(q1_all, guess)
        ok_pref = _feasible(r_all[pref, idx], h, p_pref, elbows[pref]) & waist_ok[pref, idx]
        ok_all[pref[ok_pref], idx[ok_pref]] = True
        search = np.flatnonzero(~ok_pref)
        cache: dict[bool, tuple[NDArray, NDArray]] = {}
        # With a guess every branch competes (nearest in joint space wins); without one the
        # branches are tried in order, so most targets cost one branch's search.
        for b, (back, elbow) in enumerate(_BRANCHES):
            if search.size == 0:
                break
            rows = search[waist_ok[b, search]]
            if rows.size:
                bounds = _bounds_for(cache, back, rows, r_all[b], h)
                pb, found = _nearest_feasible_pitch(
                    r_all[b, rows], h[rows], p_pref[rows], elbow, bounds, pref[rows] == b
                )
                pitch_all[b, rows] = pb
                ok_all[b, rows] = found
            if guess is None:
                search = search[~ok_all[b, search]]

    # Without a guess the first branch that reaches wins (forward before back, elbow up
    # before down); with one, where several reach, the nearest in joint space.
    best = np.argmax(ok_all, axis=0)
    if guess is not None:
        multi = np.flatnonzero(ok_all.sum(axis=0) > 1)
        if multi.size:
            g = guess[multi]
            cost = np.full((n_br, multi.size), np.inf)
            for b, (_, elbow) in enumerate(_BRANCHES):
                q2, q3, q4, _ = _planar(r_all[b, multi], h[multi], pitch_all[b, multi], elbow)
                c = _wrap_distance(q1_all[b, multi], g[:, 0]) + (
                    np.abs(q2 - g[:, 1]) + np.abs(q3 - g[:, 2]) + np.abs(q4 - g[:, 3])
                )
                cost[b] = np.where(ok_all[b, multi], c, np.inf)
            best[multi] = np.argmin(cost, axis=0)
    solved = ok_all[best, idx]
    q = np.empty((n, 5))
    q[:, 0] = q1_all[best, idx]
    q[:, 1], q[:, 2], q[:, 3], _ = _planar(r_all[best, idx], h, pitch_all[best, idx], elbows[best])

    if not np.all(solved):
        fallback = _closest_reachable if nearest else _stretched
        q[~solved] = fallback(
            rho[~solved],
            h[~solved],
            az[~solved],
            pitch_arr[~solved] if fixed_pitch else None,
            p[~solved],
        )

    np.clip(q, _LO, _HI, out=q)
    q[:, 4] = np.clip(roll_arr, _LO[4], _HI[4])
    err = np.linalg.norm(ee_position(q) - p, axis=1)
    return IKResult(
        q=q,
        success=err <= SUCCESS_TOLERANCE_M,
        position_error=err,
        pitch=q[:, 1:4].sum(axis=1),
    )


# --------------------------------------------------------------------------- one target
# The same algorithm as solve_ik_batch for N = 1, in scalar math: NumPy's per-call overhead
# would dominate (a cold search is ~100 array operations).

_TWO_PI = 2.0 * math.pi
_GAMMAS = (0.0, float(-_LO[2] - _BETA0), float(-_HI[2] - _BETA0))  # as _boundary_pitches
_REACH_D2 = tuple(_A2 * _A2 + _A3 * _A3 + 2 * _A2 * _A3 * math.cos(g) for g in _GAMMAS)
_SHOULDER_ELBOW = tuple(
    (_A2 * math.cos(_BETA0 - lim), _A2 * math.sin(_BETA0 - lim)) for lim in ARM_JOINT_LIMITS[1]
)
_WRIST_LINKS = tuple(
    (
        math.hypot(_A3 * math.cos(lim) + _D5, _A3 * math.sin(lim)),
        math.atan2(_A3 * math.sin(lim), _A3 * math.cos(lim) + _D5),
    )
    for lim in ARM_JOINT_LIMITS[3]
)
_NAN = float("nan")


def _wrap(a: float) -> float:
    return (a + math.pi) % _TWO_PI - math.pi


def _planar1(r: float, h: float, pitch: float, elbow: float) -> tuple[float, float, float, bool]:
    """``_planar`` for one target."""
    rw = r - _D5 * math.cos(pitch)
    hw = h + _D5 * math.sin(pitch)
    c = (rw * rw + hw * hw - _A2 * _A2 - _A3 * _A3) / (2.0 * _A2 * _A3)
    reachable = -1.0 <= c <= 1.0
    gamma = elbow * math.acos(min(1.0, max(-1.0, c)))
    alpha1 = math.atan2(hw, rw) - math.atan2(_A3 * math.sin(gamma), _A2 + _A3 * math.cos(gamma))
    q2 = _wrap(_BETA0 - alpha1)
    q3 = -gamma - _BETA0
    return q2, q3, pitch - q2 - q3, reachable


def _feasible1(r: float, h: float, pitch: float, elbow: float) -> tuple[float, ...] | None:
    """``_feasible`` for one target: (shoulder, elbow, wrist_angle) if inside the limits."""
    q2, q3, q4, ok = _planar1(r, h, pitch, elbow)
    if (
        ok
        and _LO_F[1] - _LIMIT_SLACK <= q2 <= _HI_F[1] + _LIMIT_SLACK
        and _LO_F[2] - _LIMIT_SLACK <= q3 <= _HI_F[2] + _LIMIT_SLACK
        and _LO_F[3] - _LIMIT_SLACK <= q4 <= _HI_F[3] + _LIMIT_SLACK
    ):
        return q2, q3, q4
    return None


def _circle_roots1(tx: float, ty: float, k: float) -> tuple[float, float]:
    rho = math.hypot(tx, ty)
    if not abs(k) <= rho or rho == 0.0:
        return _NAN, _NAN
    c = math.acos(k / rho)
    base = math.atan2(ty, tx)
    return base + c, base - c


def _candidates1(r: float, h: float, p0: float) -> list[float]:
    """p0 and ``_boundary_pitches`` as in ``_nearest_feasible_pitch`` (nudged, live), nearest
    to p0 first, ties in the batch solver's column order."""
    rr = r * r + h * h
    plus, minus = [], []
    for d2 in _REACH_D2:
        a, b = _circle_roots1(r, h, (rr + _D5 * _D5 - d2) / (2 * _D5))
        plus.append(-a)
        minus.append(-b)
    roots = plus + minus
    plus, minus = [], []
    for ex, ey in _SHOULDER_ELBOW:
        tx, ty = r - ex, h - ey
        a, b = _circle_roots1(tx, ty, (tx * tx + ty * ty + _D5 * _D5 - _A3 * _A3) / (2 * _D5))
        plus.append(-a)
        minus.append(-b)
    roots += plus + minus
    plus, minus = [], []
    for ell, chi in _WRIST_LINKS:
        a, b = _circle_roots1(r, h, (rr + ell * ell - _A2 * _A2) / (2 * ell))
        plus.append(chi - a)
        minus.append(chi - b)
    roots += plus + minus
    base = [v - _TWO_PI if v >= math.pi else v + _TWO_PI if v < -math.pi else v for v in roots]
    twin = [v + _TWO_PI if v < _PITCH_MAX - _TWO_PI else v - _TWO_PI for v in base]
    live = [(0.0, -1, p0)] if _PITCH_MIN <= p0 <= _PITCH_MAX else []  # p0 itself first
    for i, v in enumerate(base + twin):
        if v != v:  # NaN: no intersection
            continue
        c = v + _NUDGE * ((v > p0) - (v < p0))
        if _PITCH_MIN <= c <= _PITCH_MAX:
            live.append((abs(c - p0), i, c))
    live.sort()
    return [c for _, _, c in live]


def _solve_one(
    x: float,
    y: float,
    z: float,
    pitch: float | None,
    roll: float,
    guess: NDArray | None,
    nearest: bool,
) -> IKResult | None:
    """``solve_ik_batch`` for one target; None where the batch solver must answer (a target on
    the waist axis, or an unreachable one with ``nearest``)."""
    rho = math.hypot(x, y)
    if rho < 1e-12:
        return None
    az = math.atan2(y, x)
    flipped = az - math.pi if az > 0 else az + math.pi
    h = z - _D1
    q1s = (az, az, flipped, flipped)
    rs = (rho, rho, -rho, -rho)
    waist_ok = [_LO_F[0] <= q1 <= _HI_F[0] for q1 in q1s]
    if guess is None:
        p_pref, pref = 0.0, 0
    else:
        g = [float(v) for v in guess]
        p_pref = g[1] + g[2] + g[3]
        back = abs(_wrap(flipped - g[0])) < abs(_wrap(az - g[0]))
        pref = 2 * back + (-g[2] - _BETA0 > 0.0)
    # (branch, pitch, (shoulder, elbow, wrist_angle)) of the branches that reach
    sols: list[tuple[int, float, tuple[float, ...]]] = []
    if pitch is not None:
        for b, (_, elbow) in enumerate(_BRANCHES):
            qs = _feasible1(rs[b], h, pitch, elbow) if waist_ok[b] else None
            if qs is not None:
                sols.append((b, pitch, qs))
    elif waist_ok[pref] and (qs := _feasible1(rs[pref], h, p_pref, _BRANCHES[pref][1])):
        sols = [(pref, p_pref, qs)]
    else:
        cands: dict[bool, list[float]] = {}
        for b, (back, elbow) in enumerate(_BRANCHES):
            if not waist_ok[b]:
                continue
            if back not in cands:
                cands[back] = _candidates1(rs[b], h, p_pref)
            for c in cands[back]:
                qs = _feasible1(rs[b], h, c, elbow)
                if qs is not None:
                    sols.append((b, c, qs))
                    break
            if sols and guess is None:
                break
    if sols:
        best, best_cost = None, math.inf
        for b, pb, (q2, q3, q4) in sols:
            if guess is None:
                cost = abs(pb - p_pref) + _BRANCH_PENALTY_F[b]
            else:
                cost = abs(_wrap(q1s[b] - g[0])) + (
                    abs(q2 - g[1]) + abs(q3 - g[2]) + abs(q4 - g[3])
                )
            if cost < best_cost:
                best, best_cost = (q1s[b], q2, q3, q4), cost
        q = list(best)
    elif nearest:
        return None
    else:  # _stretched
        best_err = math.inf
        for b, (_, elbow) in enumerate(_BRANCHES):
            pb = -math.atan2(h, rs[b]) if pitch is None else pitch
            q2, q3, q4, _ = _planar1(rs[b], h, pb, elbow)
            qb = [min(_HI_F[j], max(_LO_F[j], v)) for j, v in enumerate((q1s[b], q2, q3, q4))]
            ex, ey, ez = ee_position_single(qb + [0.0])
            err = math.sqrt((ex - x) ** 2 + (ey - y) ** 2 + (ez - z) ** 2)
            if err < best_err - _TIE_M:
                q, best_err = qb, err
    q = [min(_HI_F[j], max(_LO_F[j], v)) for j, v in enumerate(q[:4])]
    q.append(min(_HI_F[4], max(_LO_F[4], roll)))
    ex, ey, ez = ee_position_single(q)
    err = math.sqrt((ex - x) ** 2 + (ey - y) ** 2 + (ez - z) ** 2)
    return IKResult(
        q=np.array(q),
        success=err <= SUCCESS_TOLERANCE_M,
        position_error=err,
        pitch=q[1] + q[2] + q[3],
    )


def solve_ik(
    position: ArrayLike,
    pitch: float | None = None,
    roll: float = 0.0,
    q_guess: ArrayLike | None = None,
    nearest: bool = False,
) -> IKResult:
    """Inverse kinematics for one target; see ``solve_ik_batch`` for the arguments.

    Returns:
        IKResult with ``q`` of shape (5,) and scalar ``success``, ``position_error``, ``pitch``.
    """
    p = _as_float(position, "position")
    if p.shape != (3,):
        raise ConfigError(f"position must have shape (3,) (x, y, z in metres); got {position!r}")
    if not math.isfinite(p[0] + p[1] + p[2]):
        raise ConfigError("position contains NaN or inf")
    guess = None if q_guess is None else _as_float(q_guess, "q_guess")
    if guess is not None and (guess.shape != (5,) or not math.isfinite(float(guess.sum()))):
        raise ConfigError(f"q_guess must be 5 finite joint angles; got {q_guess!r}")
    roll = _scalar(roll, "roll")
    if pitch is not None:
        pitch = _scalar(pitch, "pitch")
    one = _solve_one(float(p[0]), float(p[1]), float(p[2]), pitch, roll, guess, nearest)
    if one is not None:
        return one
    res = solve_ik_batch(p[None], pitch=pitch, roll=roll, q_guess=guess, nearest=nearest)
    return IKResult(
        q=res.q[0],
        success=bool(res.success[0]),
        position_error=float(res.position_error[0]),
        pitch=float(res.pitch[0]),
    )
