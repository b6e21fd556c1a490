"""Every shell command of docs/*.md is accounted for, and those that run on a CPU in seconds
run as written (issue 30 §4), as tests/test_readme.py does for the README's quick start.

Each command (a line of a ``bash``/``sh``/``shell`` block, ``\\`` continuations joined) is either
in ``RUN`` (run here, in a fresh folder holding ``agents/``, ``examples/``, ``configs/`` and the
scripts the docs name as placeholders) or matched by ``SKIP`` with the reason it cannot run
here. A new command in the docs fails ``test_every_docs_command_is_run_or_skipped_with_a_reason``
until it is classified. A ``run-script`` with ``--log`` must also leave a clean ``checks.json``:
the example the docs tell owners to run on the real arm touches nothing and reaches every goal.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = sorted((REPO / "docs").glob("*.md"))

#: Commands run as written, in the order of their page (each in the folder the ones before it
#: wrote: a replay reads the run-script log above it).
RUN = (
    "rx150 run-script --log runs/sim examples/interbotix/joint_moves.py",
    "rx150 run-script my_script.py",
    "rx150 run-script --log runs/try1 my_script.py",
    "rx150 run-script --as-model rx150 demo_for_wx250.py",
    "rx150 run-script --log runs/try1 my_script.py ARG1 --my-flag --log x",
    "rx150 run-script --scene table --cube 0.25 0 --place 0.2 0.15 "
    "examples/interbotix/pick_place_table.py",
    "rx150 view RX150Waypoints-v0 --seed 0 --out runs/view/waypoints.html",
    "rx150 run-script --log runs/square examples/interbotix/square_vertical.py",
    "rx150 replay runs/square --view --out runs/square-replay",
    "rx150 collect --env RX150PickPlace-v0 --episodes 2 --out datasets",
    "rx150 view datasets/rx150/pickplace-scripted-v0 --episode 1 "
    "--out runs/view/pickplace-ep1.html",
)
#: Why the others do not run here (a pattern of the command -> the reason).
SKIP = {
    r"--hardware /dev/ttyUSB0|--robot\.port=/dev/ttyUSB0|hw (scan|read|check) /dev/ttyUSB0": (
        "a real arm"
    ),
    r"/dev/pts/N|^rx150 hw simulate": "a simulated chain in the background, on a pty of its own"
    " (tests/hardware run it)",
    r"^rx150 replay runs/arm": "the log of a real arm",
    r"^\.venv-lerobot/|^make (setup|test)-lerobot": "the LeRobot venv (-m lerobot tests)",
    r"^bash agents/train_act_lerobot\.sh|^python agents/plot_lerobot": "LeRobot training (hours)",
    r"^rx150 sweep|^RAY_AUTH_MODE=token rx150 sweep|^ray |^rsync ": "Ray sweeps (minutes; "
    "tests/rl/test_sweep.py runs small ones)",
    r"^rx150 evaluate runs/sweep_lr": "the run of a sweep above",
    r"^python agents/train_rllib\.py": "RLlib training (minutes)",
    r"^pip install|warp_setup|bench_warp": "a GPU and the warp extra",
    r"--realtime my_script\.py": "wall-clock speed: as long as the script's moves (tens of s)",
    r"--video --log runs/try1": "rendering a video (software GL here: minutes)",
    r"^rx150 run-script SCRIPT": "a placeholder for the owner's script",
    r"^python3\.12 -m venv /tmp/one": "a dry run of pip resolving every extra (minutes, PyPI)",
    r"--out runs/mujoco_versions/": "re-measuring the shipped figures on 100+ episodes (minutes; "
    "tests/test_compat.py and the fingerprints check the versions)",
    r"--seed 1000000 --out runs/validation/": "evaluating a training run of minutes (its 512 "
    "episodes: 2 min)",
    r"--out results/test_range/": "re-measuring the shipped figures on the test range (minutes; "
    "tests/rl/test_seeds.py checks the default range)",
    r"^python benchmarks/bench_time_to_target\.py|^rx150 train --config configs/ppo_reach_fast": (
        "training races (minutes; tests/rl/test_bench_time_to_target.py runs tiny ones)"
    ),
    r"^rx150 train --config configs/ppo_reach_precise\.yaml --init-from": (
        "a 1 M-step fine-tune (20+ min; tests/envs/test_reach.py checks the kernel term, "
        "tests/rl/test_training.py fine-tuning from a run)"
    ),
    r"^rx150 train --config configs/tqc_dagger_pickplace_nearest\.yaml|"
    r"^python agents/train_residual_pickplace\.py --config configs/residual_ppo_pickplace_nearest"
    r"|^python agents/evaluate_pickplace_seeds\.py runs/residual_nearest_s0": (
        "pick-and-place cloning and residual RL (10-30 min each; tests/rl/test_offpolicy.py and "
        "tests/rl/test_residual_ppo.py run small ones)"
    ),
}

#: The placeholder scripts the docs name: an RX150 script and one written for a WX250.
_MY_SCRIPT = (REPO / "examples" / "interbotix" / "joint_moves.py").read_text()


def docs_commands() -> list[tuple[str, str]]:
    """``(page, command)`` of every shell command in docs/*.md."""
    out = []
    for page in DOCS:
        blocks = re.findall(r"```(\w*)\n(.*?)```", page.read_text(), flags=re.S)
        for lang, body in blocks:
            if lang not in ("bash", "sh", "shell"):
                continue
            for line in body.replace("\\\n", " ").splitlines():
                line = re.split(r"\s#", " " + line, maxsplit=1)[0].strip()
                line = re.sub(r"\s+", " ", line)
                if line and not line.startswith("#"):
                    out.append((page.name, line))
    return out


def _reason(command: str) -> str | None:
    return next((why for pattern, why in SKIP.items() if re.search(pattern, command)), None)


def test_every_docs_command_is_run_or_skipped_with_a_reason() -> None:
    commands = docs_commands()
    assert len(commands) > 40
    unclassified = [c for c in commands if c[1] not in RUN and _reason(c[1]) is None]
    assert not unclassified, f"classify these docs commands in RUN or SKIP: {unclassified}"
    both = [c for c in commands if c[1] in RUN and _reason(c[1]) is not None]
    assert not both, both
    missing = set(RUN) - {c for _, c in commands}
    assert not missing, f"RUN names commands no longer in the docs: {missing}"


def test_the_lerobot_eval_commands_name_the_env_state_of_the_shipped_policy() -> None:
    """The shipped ACT policy observes the ``plan`` environment state: every lerobot-eval of it
    in the docs says so (without it, a shape-mismatch traceback)."""
    evals = [c for _, c in docs_commands() if "lerobot-eval" in c and "act_pick_place" in c]
    assert evals and all("--env.env_state=plan" in c for c in evals), evals


@pytest.mark.skipif(not os.environ.get("RX150_RUN_SLOW"), reason="slow: RX150_RUN_SLOW=1")
def test_the_docs_commands_that_run_on_a_cpu_run_as_written(tmp_path: Path) -> None:
    for name in ("agents", "examples", "configs"):
        (tmp_path / name).symlink_to(REPO / name)
    (tmp_path / "my_script.py").write_text(_MY_SCRIPT)
    (tmp_path / "demo_for_wx250.py").write_text(
        _MY_SCRIPT.replace('"rx150", "arm"', '"wx250", "arm"')
    )
    assert '"wx250", "arm"' in (tmp_path / "demo_for_wx250.py").read_text()
    rx150 = Path(sys.executable).with_name("rx150")
    prefix = [str(rx150)] if rx150.is_file() else [sys.executable, "-m", "rx150_env.cli"]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    for _, command in docs_commands():
        if command not in RUN:
            continue
        argv = shlex.split(command)
        out = subprocess.run(
            [*prefix, *argv[1:]], cwd=tmp_path, env=env, capture_output=True, text=True,
            timeout=300, check=False,
        )  # fmt: skip
        assert out.returncode == 0, f"{command}: {out.stderr[-2000:]}"
        if (
            argv[1] == "run-script"
            and "--log" in argv[: argv.index(next(a for a in argv[2:] if a.endswith(".py")))]
        ):
            log = tmp_path / argv[argv.index("--log") + 1]
            checks = json.loads((log / "checks.json").read_text())
            for robot, report in checks.items():
                assert report["contacts"] == [] and report["missed_goals"] == [], (command, robot)
