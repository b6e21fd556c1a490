"""Functions stay small enough to hold in one's head: outside the learning wing (``rl/``, which
has its own check) no function of the package or its plugins is longer than 80 lines, but for
the few named here, each capped at its length when it was last looked at, with why it stays
whole. A function that grows past its cap, or a new long one, fails: split it at its seams
(``interbotix/sim/runner.py``'s ``_Run`` and ``rospy_standin``, ``twin/sysid.py``'s helpers are
examples), or say here why not.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "rx150_env"
ROOTS = (PACKAGE, REPO / "lerobot_env_rx150", REPO / "lerobot_robot_rx150")
LIMIT = 80

#: ``path:function`` -> (lines at most, why it stays whole).
LONG_FUNCTIONS: dict[str, tuple[int, str]] = {
    "rx150_env/arm/ik.py:solve_ik_batch": (
        129,
        "one vectorised closed-form IK: a sequence of array steps over the same dozen "
        "arrays; pieces would pass them all along",
    ),
    "rx150_env/arm/ik.py:_solve_one": (84, "the scalar twin of solve_ik_batch, step for step"),
    "rx150_env/arm/ik.py:_nearest_feasible_pitch": (81, "one search, commented case by case"),
    "rx150_env/logs/bags.py:write_bag": (
        120,
        "one rosbags writer: connections, then each topic's messages in time order",
    ),
    "rx150_env/logs/bags.py:read_bag": (93, "its reader, topic by topic"),
    "rx150_env/demos/teleop.py:record_teleop": (
        110,
        "the teleoperation loop: keys, step, frame, episode end, in the order a person sees",
    ),
    "rx150_env/twin/sysid.py:identify": (
        106,
        "half of it is the signature and the documented arguments; the body is the fit's "
        "sequence, each stage a helper",
    ),
    "rx150_env/interbotix/arm.py:set_ee_cartesian_trajectory": (
        93,
        "mirrors the Interbotix function step for step (the mirror reads like what it mirrors)",
    ),
    "rx150_env/viewer/recording.py:record_episode": (87, "one episode, frame by frame"),
    "rx150_env/cli/baseline.py:_baseline_pick_place": (87, "one command's run and report"),
    "rx150_env/cli/baseline.py:_cmd_baseline": (81, "one command's run and report"),
    "rx150_env/twin/excite.py:record": (
        85,
        "one simulated recording of a command log, step by step",
    ),
    "rx150_env/interbotix/sim/driver.py:__init__": (
        81,
        "the simulated driver's state, one documented attribute after another",
    ),
}


def long_functions(roots: Iterable[Path], skip: Iterable[Path] = (), limit: int = LIMIT) -> dict:
    """``path:function`` -> lines, for every function longer than ``limit`` lines (docstring
    included) in the ``.py`` files under ``roots``, but those under ``skip``."""
    skipped = [Path(s) for s in skip]
    out = {}
    for root in roots:
        for path in sorted(Path(root).rglob("*.py")):
            if any(path.is_relative_to(s) for s in skipped):
                continue
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                    lines = node.end_lineno - node.lineno + 1
                    if lines > limit:
                        where = path.relative_to(REPO) if path.is_relative_to(REPO) else path
                        key = f"{where.as_posix()}:{node.name}"
                        out[key] = max(lines, out.get(key, 0))
    return out


def test_no_function_outside_rl_grows_past_80_lines() -> None:
    found = long_functions(ROOTS, skip=[PACKAGE / "rl"])
    grown = {k: n for k, n in found.items() if k not in LONG_FUNCTIONS or n > LONG_FUNCTIONS[k][0]}
    assert not grown, (
        f"functions over {LIMIT} lines (or past their cap in LONG_FUNCTIONS): {grown}; split "
        "them at their seams, or name them in LONG_FUNCTIONS with why they stay whole"
    )
    # A cap that no longer applies (the function was split or shortened) is removed too.
    stale = sorted(set(LONG_FUNCTIONS) - set(found))
    assert not stale, f"no longer over {LIMIT} lines: drop them from LONG_FUNCTIONS: {stale}"


def test_the_size_check_can_fail(tmp_path: Path) -> None:
    planted = tmp_path / "long.py"
    body = "".join(f"    x{i} = {i}\n" for i in range(LIMIT))
    planted.write_text(f"def short():\n    return 1\n\n\ndef long():\n{body}")
    found = long_functions([tmp_path])
    assert len(found) == 1 and next(iter(found.values())) == LIMIT + 1
    assert next(iter(found)).endswith(":long")
