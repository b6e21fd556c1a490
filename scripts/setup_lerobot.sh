#!/usr/bin/env bash
# The LeRobot environment (idempotent): .venv-lerobot, Python 3.12, lerobot 0.6.1 with its own
# pins (torch < 2.12, numpy < 2.3; PyPI's torch 2.11 CUDA build, which runs on the CPU too) and
# this project installed editable into it. The main .venv (Python 3.11, CPU torch 2.13, numpy
# 2.4) cannot hold LeRobot: docs/lerobot.md has the measurements behind this choice.
# Cold: about 2 min of downloads (2.9 GB) and 2-6 min of installing; 6.0 GB on disk.
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=.venv-lerobot

find_python() {
  if [ -n "${PYTHON_LEROBOT:-}" ]; then echo "$PYTHON_LEROBOT"; return; fi
  for cand in python3.12 python3.13; do
    if command -v "$cand" >/dev/null 2>&1 && "$cand" -c 'import venv' >/dev/null 2>&1; then
      command -v "$cand"; return
    fi
  done
  for cand in "${PYENV_ROOT:-$HOME/.pyenv}"/versions/3.12.*/bin/python3 \
              "${PYENV_ROOT:-$HOME/.pyenv}"/versions/3.13.*/bin/python3; do
    [ -x "$cand" ] && { echo "$cand"; return; }
  done
  return 1
}

if [ ! -x "$VENV/bin/python" ]; then
  if ! PY=$(find_python); then
    echo "setup_lerobot: LeRobot 0.6.1 needs Python >= 3.12; none found (set PYTHON_LEROBOT)" >&2
    exit 1
  fi
  "$PY" -m venv "$VENV"
fi
PIP="$VENV/bin/python -m pip --disable-pip-version-check -q"

STAMP="$VENV/.rx150-setup"
want=$(cat pyproject.toml scripts/setup_lerobot.sh | sha256sum | cut -d' ' -f1)
if [ "$(cat "$STAMP" 2>/dev/null)" != "$want" ] || ! "$VENV/bin/python" -c "import lerobot, rx150_env" 2>/dev/null; then
  $PIP install --upgrade pip >/dev/null 2>&1 || true
  # The lerobot extra pins lerobot[dataset,training]==0.6.1; pip resolves it with the project
  # (mujoco 4.0, gymnasium 1.4 and minari fit its numpy 2.2). No train extra: SB3 is not used.
  # hardware (dynamixel-sdk) for the lerobot_robot_rx150 follower; interbotix (modern-robotics)
  # for the simulated servo chain its tests drive. Not lerobot[dynamixel]: that pins
  # dynamixel-sdk < 3.9, the project's driver is tested with 4.1.
  $PIP install -e ".[lerobot,video,dev,datasets,hardware,interbotix]"
  echo "$want" > "$STAMP"
fi
echo "setup_lerobot: done ($("$VENV/bin/python" -c 'import lerobot, torch, numpy; print("lerobot", lerobot.__version__, "torch", torch.__version__, "numpy", numpy.__version__)'))"
