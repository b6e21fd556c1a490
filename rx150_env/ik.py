"""Closed-form inverse kinematics for the RX150's five joints.

A 5-joint arm can place its ``ee_gripper`` point anywhere in its workspace, but not with an
arbitrary orientation: yaw is forced to the waist angle and only the gripper *pitch* is free
(plus the wrist roll, which does not move the point). The report's solver fixed the orientation
and so missed waypoint 2. Here the pitch is chosen per target:

1. waist from ``atan2(y, x)`` (or the opposite azimuth, reaching back over the shoulder);
2. for a given pitch, the wrist point follows, and a planar two-link solve (elbow up or down)
   gives shoulder and elbow; wrist_angle closes the pitch.
3. With ``pitch=None`` the pitch is the one nearest to ``q_guess``'s pitch among those that keep
   every joint inside its limits: a coarse grid of pitches finds the feasible set, a bisection
   pushes the answer to the boundary nearest the preferred pitch. Along a path, warm-starting
   from the previous solution therefore keeps the pitch constant while it stays feasible.

Pitch is ``shoulder + elbow + wrist_angle`` in the robot's convention (positive tips the gripper
down, 0 is horizontal). Pure NumPy and vectorised over targets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rx150_env.kinematics import ARM_JOINT_LIMITS, RX150_DH, ee_position, ee_position_single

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
_NUDGE = 1e-9  # rad inside an interval end: FK stays exact, joints stay inside the limits
# Branches: (waist reaches back over the shoulder?, elbow sign). Elbow sign -1 is "elbow up",
# the arm's natural configuration (elbow = 0 lies on it).
_BRANCHES = ((False, -1.0), (False, 1.0), (True, -1.0), (True, 1.0))
# Without a guess the branches are taken in this order (the penalty dwarfs any pitch distance).
_BRANCH_PENALTY = np.array([0.0, 100.0, 200.0, 300.0])


def max_reach() -> float:
    """Distance (m) from the shoulder axis to the farthest ee_gripper point."""
    return _A2 + _A3 + _D5


@dataclass(frozen=True)
class IKResult:
    """Inverse kinematics answer (fields gain a leading N dimension from ``solve_ik_batch``).

    Attributes:
        q: Joint angles (..., 5) inside the limits (rad). For an unreachable target, the
            solution whose end effector is nearest the target along the arm's stretch.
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
        raise ValueError(f"{name} must be numeric; got {value!r}") from exc
    if raw.dtype.kind not in "biuf":
        raise ValueError(f"{name} must be numeric; got {value!r}")
    return raw.astype(np.float64)


def _per_target(value: ArrayLike, name: str, n: int) -> NDArray[np.float64]:
    """A scalar or (N,) argument as a finite (N,) array."""
    arr = _as_float(value, name)
    if arr.shape not in ((), (n,)):
        raise ValueError(f"{name} must be a scalar or have shape ({n},); got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (rad)")
    return np.broadcast_to(arr, (n,))


def _scalar(value: Any, name: str) -> float:
    # The per-step path: plain floats skip the array machinery.
    if isinstance(value, (float, int)) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    return float(_per_target(value, name, 1)[0])


def _as_positions(position: ArrayLike, name: str) -> NDArray[np.float64]:
    p = _as_float(position, name)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3) (x, y, z in metres); got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} contains NaN or inf")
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


def _circle_roots(tx: NDArray, ty: NDArray, k: NDArray) -> tuple[NDArray, NDArray]:
    """The two angles a with tx cos(a) + ty sin(a) = k (NaN where none exists)."""
    rho = np.hypot(tx, ty)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.arccos(np.where(np.abs(k) <= rho, k / rho, np.nan))
    base = np.arctan2(ty, tx)
    return base + c, base - c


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
    r, h = r[:, None], h[:, None]
    roots = []
    # Reach / elbow limits: |T - d5 u|^2 = D^2  =>  T . u = (rho^2 + d5^2 - D^2) / (2 d5).
    gam = np.array([0.0, np.pi, -_LO[2] - _BETA0, -_HI[2] - _BETA0])
    d_star2 = _A2 * _A2 + _A3 * _A3 + 2 * _A2 * _A3 * np.cos(gam)
    k = (r * r + h * h + _D5 * _D5 - d_star2) / (2 * _D5)
    roots += [-a for a in _circle_roots(r, h, k)]
    # Shoulder limits: elbow fixed at E, |(T - E) - d5 u|^2 = a3^2.
    ang = _BETA0 - ARM_JOINT_LIMITS[1]
    ex, ey = _A2 * np.cos(ang), _A2 * np.sin(ang)
    tx, ty = r - ex, h - ey
    k = (tx * tx + ty * ty + _D5 * _D5 - _A3 * _A3) / (2 * _D5)
    roots += [-a for a in _circle_roots(tx, ty, k)]
    # Wrist_angle limits: elbow-to-ee vector is R(-p) c, |c| = l at angle chi.
    lim = ARM_JOINT_LIMITS[3]
    cx, cy = _A3 * np.cos(lim) + _D5, _A3 * np.sin(lim)
    ell, chi = np.hypot(cx, cy), np.arctan2(cy, cx)
    k = (r * r + h * h + ell * ell - _A2 * _A2) / (2 * ell)
    roots += [chi - a for a in _circle_roots(r, h, k)]
    base = np.mod(np.concatenate(roots, axis=1) + np.pi, 2 * np.pi) - np.pi
    # The same direction as a pitch 2 pi away is a different (wrist) configuration. The pitch
    # range (-5.38 to 5.55 rad) is shorter than 4 pi, so each root has at most one such twin.
    twin = np.where(base < _PITCH_MAX - 2 * np.pi, base + 2 * np.pi, base - 2 * np.pi)
    return np.concatenate([base, twin], axis=1)


def _nearest_feasible_pitch(
    r: NDArray, h: NDArray, p0: NDArray, elbow: float, bounds: NDArray
) -> tuple[NDArray, NDArray[np.bool_]]:
    """Per target, the feasible pitch nearest to p0: p0 itself or an interval end."""
    # Nudge each end away from p0, into the interval it may bound; p0 itself comes first so
    # that it wins whenever it is feasible.
    cand = np.concatenate([p0[:, None], bounds + _NUDGE * np.sign(bounds - p0[:, None])], axis=1)
    # Most candidates are void (no circle intersection) or outside the pitch range the three
    # pitch joints can sum to: test only the rest.
    live = np.isfinite(cand) & (cand >= _PITCH_MIN) & (cand <= _PITCH_MAX)
    rows, cols = np.nonzero(live)
    ok = np.zeros(cand.shape, dtype=bool)
    ok[rows, cols] = _feasible(r[rows], h[rows], cand[rows, cols], elbow)
    dist = np.where(ok, np.abs(cand - p0[:, None]), np.inf)
    best = np.argmin(dist, axis=1)
    rows = np.arange(r.size)
    return cand[rows, best], np.isfinite(dist[rows, best])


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


def solve_ik_batch(
    positions: ArrayLike,
    pitch: float | ArrayLike | None = None,
    roll: float | ArrayLike = 0.0,
    q_guess: ArrayLike | None = None,
) -> IKResult:
    """Vectorised inverse kinematics for N target positions.

    Args:
        positions: Targets (N, 3) in the base frame (m).
        pitch: Gripper pitch (rad), scalar or (N,). ``None`` picks, per target, the feasible
            pitch nearest to ``q_guess``'s (or to 0 without a guess).
        roll: wrist_rotate angle (rad), scalar or (N,); clipped to its limits.
        q_guess: Joint angles (5,) or (N, 5) to stay near: decides the pitch preference and,
            among the waist/elbow branches that reach, the one nearest to it wins.

    Returns:
        IKResult with fields of leading dimension N.

    Raises:
        ValueError: bad shapes or non-finite inputs.
    """
    p = _as_positions(positions, "positions")
    n = p.shape[0]
    if q_guess is not None:
        guess = _as_float(q_guess, "q_guess")
        if guess.shape not in ((5,), (n, 5)) or not np.all(np.isfinite(guess)):
            raise ValueError(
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
    q1_all = np.empty((n_br, n))
    r_all = np.empty((n_br, n))
    for b, (back, _) in enumerate(_BRANCHES):
        q1_all[b] = np.where(az > 0, az - np.pi, az + np.pi) if back else az
        r_all[b] = -rho if back else rho
    waist_ok = (q1_all >= _LO[0]) & (q1_all <= _HI[0])
    pitch_all = np.broadcast_to(pitch_arr if fixed_pitch else p_pref, (n_br, n)).copy()
    ok_all = np.zeros((n_br, n), dtype=bool)
    for b, (_, elbow) in enumerate(_BRANCHES):
        ok_all[b] = _feasible(r_all[b], h, pitch_all[b], elbow) & waist_ok[b]
    if not fixed_pitch:
        # Where the preferred pitch fails on the preferred branch, search every branch's
        # feasible pitches (exact interval ends) for the nearest one.
        pref = _preferred_branch(q1_all, guess)
        search = np.flatnonzero(~ok_all[pref, np.arange(n)])
        unsolved = search.copy()
        # With a guess every branch competes (nearest in joint space wins); without one the
        # branches are tried in order, so most targets cost one branch's search.
        for b in range(n_br):
            if search.size == 0:
                break
            _, elbow = _BRANCHES[b]
            rs, hs = r_all[b, search], h[search]
            pb, found = _nearest_feasible_pitch(
                rs, hs, p_pref[search], elbow, _boundary_pitches(rs, hs)
            )
            found &= waist_ok[b, search]
            pitch_all[b, search] = pb
            ok_all[b, search] = found
            if guess is None:
                search = search[~found]
        # Targets solved on the preferred pitch and branch keep that branch.
        done = np.ones(n, dtype=bool)
        done[unsolved] = False
        ok_all[:, done] = False
        ok_all[pref[done], np.flatnonzero(done)] = True
    q_all = np.empty((n_br, n, 5))
    for b, (_, elbow) in enumerate(_BRANCHES):
        q2, q3, q4, _ = _planar(r_all[b], h, pitch_all[b], elbow)
        q_all[b] = np.stack([q1_all[b], q2, q3, q4, roll_arr], axis=1)

    if guess is not None:
        cost = _wrap_distance(q_all[..., 0], guess[:, 0]) + np.abs(
            q_all[..., 1:4] - guess[:, 1:4]
        ).sum(axis=-1)
    else:
        cost = np.abs(pitch_all - p_pref) + _BRANCH_PENALTY[:, None]
    cost = np.where(ok_all, cost, np.inf)
    best = np.argmin(cost, axis=0)
    idx = np.arange(n)
    q = q_all[best, idx]
    solved = ok_all[best, idx]

    if not np.all(solved):
        q[~solved] = _closest_reachable(
            rho[~solved],
            h[~solved],
            az[~solved],
            pitch_arr[~solved] if fixed_pitch else None,
            p[~solved],
        )

    q = np.clip(q, _LO, _HI)
    q[:, 4] = np.clip(roll_arr, _LO[4], _HI[4])
    err = np.linalg.norm(ee_position(q) - p, axis=1)
    return IKResult(
        q=q,
        success=err <= SUCCESS_TOLERANCE_M,
        position_error=err,
        pitch=q[:, 1:4].sum(axis=1),
    )


def _solve_fast(
    x: float, y: float, z: float, pitch: float, roll: float, guess: NDArray | None
) -> IKResult | None:
    """Scalar path for the common case: the preferred branch at the preferred pitch works."""
    az = math.atan2(y, x)
    rho = math.hypot(x, y)
    back, elbow = False, -1.0
    if rho < 1e-12:
        return None  # on the waist axis the batch solver keeps the guessed waist
    if guess is not None:
        flipped = az - math.pi if az > 0 else az + math.pi
        back = abs(math.remainder(flipped - guess[0], 2 * math.pi)) < abs(
            math.remainder(az - guess[0], 2 * math.pi)
        )
        elbow = 1.0 if -guess[2] - _BETA0 > 0.0 else -1.0
        if back:
            az, rho = flipped, -rho
    h = z - _D1
    rw = rho - _D5 * math.cos(pitch)
    hw = h + _D5 * math.sin(pitch)
    c = (rw * rw + hw * hw - _A2 * _A2 - _A3 * _A3) / (2.0 * _A2 * _A3)
    if not -1.0 <= c <= 1.0 or not (_LO[4] <= roll <= _HI[4]):
        return None
    gamma = elbow * math.acos(c)
    alpha1 = math.atan2(hw, rw) - math.atan2(_A3 * math.sin(gamma), _A2 + _A3 * math.cos(gamma))
    q2 = math.remainder(_BETA0 - alpha1, 2 * math.pi)
    q3 = -gamma - _BETA0
    q4 = pitch - q2 - q3
    q = (az, q2, q3, q4, roll)
    for j in range(4):
        if not _LO_F[j] - _LIMIT_SLACK <= q[j] <= _HI_F[j] + _LIMIT_SLACK:
            return None
    qa = np.clip(np.array(q), _LO, _HI)
    ex, ey, ez = ee_position_single(qa)
    err = math.sqrt((ex - x) ** 2 + (ey - y) ** 2 + (ez - z) ** 2)
    return IKResult(q=qa, success=err <= SUCCESS_TOLERANCE_M, position_error=err, pitch=pitch)


def solve_ik(
    position: ArrayLike,
    pitch: float | None = None,
    roll: float = 0.0,
    q_guess: ArrayLike | None = None,
) -> IKResult:
    """Inverse kinematics for one target; see ``solve_ik_batch`` for the arguments.

    Returns:
        IKResult with ``q`` of shape (5,) and scalar ``success``, ``position_error``, ``pitch``.
    """
    p = _as_float(position, "position")
    if p.shape != (3,):
        raise ValueError(f"position must have shape (3,) (x, y, z in metres); got {position!r}")
    if not math.isfinite(p[0] + p[1] + p[2]):
        raise ValueError("position contains NaN or inf")
    guess = None if q_guess is None else _as_float(q_guess, "q_guess")
    if guess is not None and (guess.shape != (5,) or not math.isfinite(float(guess.sum()))):
        raise ValueError(f"q_guess must be 5 finite joint angles; got {q_guess!r}")
    roll = _scalar(roll, "roll")
    if pitch is not None:
        pitch = _scalar(pitch, "pitch")
    p_pref = pitch if pitch is not None else (0.0 if guess is None else float(guess[1:4].sum()))
    fast = _solve_fast(float(p[0]), float(p[1]), float(p[2]), p_pref, float(roll), guess)
    if fast is not None and (fast.success or pitch is not None):
        return fast
    res = solve_ik_batch(p[None], pitch=pitch, roll=roll, q_guess=guess)
    return IKResult(
        q=res.q[0],
        success=bool(res.success[0]),
        position_error=float(res.position_error[0]),
        pitch=float(res.pitch[0]),
    )
