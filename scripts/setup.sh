#!/usr/bin/env bash
# One-time set-up on a fresh machine (idempotent): system libraries for headless rendering,
# a virtual environment in .venv, PyTorch (the CPU build when there is no NVIDIA GPU), and the
# project with its train, offpolicy, video, interbotix, dev, logs, datasets, hardware, warp
# and ray extras, and the check that mujoco-warp is of the installed MuJoCo's release series
# (pip does not check it).
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PYTHON:-python3}
VENV=.venv

# Headless OpenGL for MuJoCo's offscreen renderer (MUJOCO_GL=egl or osmesa), ffmpeg for mp4 and
# chromium for the browser viewer's tests (rx150 view: tests/viewer/test_viewer_browser.py).
need_apt=()
for pkg in libegl1 libosmesa6 libgl1 ffmpeg chromium; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need_apt+=("$pkg")
done
if [ ${#need_apt[@]} -gt 0 ] && command -v apt-get >/dev/null 2>&1; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && command -v sudo >/dev/null 2>&1 && SUDO="sudo"
  echo "setup: installing ${need_apt[*]}"
  $SUDO apt-get update -qq >/dev/null 2>&1 || true
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
    "${need_apt[@]}" >/dev/null || echo "setup: warning: could not install ${need_apt[*]}"
fi

[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
PIP="$VENV/bin/python -m pip --disable-pip-version-check -q"
$PIP install --upgrade pip >/dev/null 2>&1 || true

# PyTorch: pyproject asks for torch>=2.3. Installed first, so that resolving the extras below
# finds it satisfied instead of pulling a multi-GB CUDA build onto a CPU-only machine.
if ! "$VENV/bin/python" -c "import torch" >/dev/null 2>&1; then
  TORCH=${TORCH_VERSION:-2.13.0}
  if command -v nvidia-smi >/dev/null 2>&1; then
    $PIP install "torch==$TORCH"
  elif curl -s -m 5 -o /dev/null https://download.pytorch.org/whl/cpu/; then
    $PIP install "torch==$TORCH" --index-url https://download.pytorch.org/whl/cpu
  else
    # No PyTorch index reachable: the local wheel cache / PyPI (a CPU build where one is cached).
    $PIP install "torch==$TORCH"
  fi
fi

# The editable install is redone only when what it reads changed (pyproject.toml, this script):
# code edits need no reinstall, and a warm `make test` skips 9 s of pip.
STAMP="$VENV/.rx150-setup"
want=$(cat pyproject.toml scripts/setup.sh | sha256sum | cut -d' ' -f1)
if [ "$(cat "$STAMP" 2>/dev/null)" != "$want" ] || ! "$VENV/bin/python" -c "import rx150_env" 2>/dev/null; then
  $PIP install -e ".[train,offpolicy,video,interbotix,dev,logs,datasets,hardware,warp,ray]"
  echo "$want" > "$STAMP"
fi
# mujoco-warp reads MuJoCo's model structs: the two must be of one release series.
if ! "$VENV/bin/python" -m rx150_env.envs.warp_setup; then
  echo "setup: error: mujoco-warp does not match mujoco (see above); pip install -e '.[warp]'" >&2
  exit 1
fi
echo "setup: done ($("$VENV/bin/python" -c 'import rx150_env; print("rx150-env", rx150_env.__version__)'))"
