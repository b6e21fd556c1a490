#!/usr/bin/env bash
# make test-compat: the core tests (envs, fingerprints, arm, missions, sim, logs, the window) on
# the newest supported pair of Python and MuJoCo (pyproject.toml; the oldest pair, Python 3.11 +
# MuJoCo 4.0.1, is .venv itself, where make test runs the whole suite), each in a
# virtual environment of its own under .venv-compat/ that this script builds on a cold machine:
# the project's core dependencies and its dev/logs/interbotix/hardware/video extras, read from
# pyproject.toml, with mujoco pinned to the pair's release. No torch: the tests that need it
# (Stable-Baselines3) skip there and run in .venv. Warm (the venv's stamp matches), a pair costs
# only its tests. Measured cold on the shared 2-core machine (load average 11-21): Python 3.11 +
# MuJoCo 4.0.1 set-up 349 s, tests 493 s; Python 3.13 + MuJoCo 4.2.0 set-up 198 s, tests 398 s
# (24 min in all, 5 min 18 s of user CPU); warm, the tests alone: 333 s and 266 s.
#
#   RX150_COMPAT_PAIRS   pairs to run, "PYTHON:MUJOCO ..." (default "3.13:4.2.0"; add 3.11:4.0.1
#                        for the oldest pair without torch, in a venv of its own)
#   RX150_COMPAT_STRICT  1: a Python that cannot be found fails the job (default: skipped, said)
#
# A Python is looked for as ~/.pyenv/versions/X.Y.*/bin/python (the newest patch), then
# pythonX.Y on PATH.
set -euo pipefail
cd "$(dirname "$0")/.."

PAIRS=${RX150_COMPAT_PAIRS:-"3.13:4.2.0"}
ROOT=.venv-compat
CORE_TESTS=(tests/envs tests/arm tests/missions tests/sim tests/logs tests/test_compat.py)
EXTRAS=dev,logs,interbotix,hardware,video

find_python() {  # X.Y -> a python executable of that version, or nothing
  local v=$1 p
  for p in $(ls -d "$HOME"/.pyenv/versions/"$v".*/bin/python 2>/dev/null | sort -V -r); do
    "$p" -c 'import sys, venv' >/dev/null 2>&1 && { echo "$p"; return; }
  done
  p=$(command -v "python$v" 2>/dev/null || true)
  [ -n "$p" ] && "$p" -c 'import venv' >/dev/null 2>&1 && echo "$p"
  return 0
}

# pyproject's core dependencies and extras (one per line), mujoco replaced by the pair's pin.
requirements() {  # python mujoco-version
  "$1" - "$2" "$EXTRAS" <<'EOF'
import re, sys, tomllib
project = tomllib.load(open("pyproject.toml", "rb"))["project"]
reqs = list(project["dependencies"])
for extra in sys.argv[2].split(","):
    reqs += project["optional-dependencies"][extra]
out = [r for r in reqs if not re.match(r"mujoco\s*[<>=!~]", r)] + [f"mujoco=={sys.argv[1]}"]
print("\n".join(out))
EOF
}

failed=() skipped=() summary=()
for pair in $PAIRS; do
  py=${pair%%:*} mj=${pair##*:}
  python=$(find_python "$py")
  if [ -z "$python" ]; then
    echo "compat: SKIPPED Python $py + MuJoCo $mj: no Python $py (looked in ~/.pyenv/versions and for python$py on PATH; pyenv install $py)" >&2
    skipped+=("$pair")
    continue
  fi
  venv=$ROOT/py$py-mujoco$mj
  start=$(date +%s)
  reqs=$(requirements "$python" "$mj")
  want=$(printf '%s\n%s\n' "$("$python" -V 2>&1)" "$reqs" | sha256sum | cut -d' ' -f1)
  if [ "$(cat "$venv/.rx150-compat" 2>/dev/null)" != "$want" ]; then
    echo "compat: building $venv ($("$python" -V 2>&1), mujoco $mj)"
    rm -rf "$venv"
    "$python" -m venv "$venv"
    printf '%s\n' "$reqs" > "$venv/requirements.txt"
    # (pip's one-line notes about this machine's local index folders are dropped, not errors)
    "$venv/bin/python" -m pip --disable-pip-version-check -q install -r "$venv/requirements.txt" \
      2>&1 | { grep -v "is ignored: it is neither a file nor a directory" || true; }
    echo "$want" > "$venv/.rx150-compat"
  fi
  built=$(date +%s)
  echo "compat: $("$venv/bin/python" -V), mujoco $("$venv/bin/python" -c 'import mujoco; print(mujoco.__version__)'), numpy $("$venv/bin/python" -c 'import numpy; print(numpy.__version__)'): ${CORE_TESTS[*]}"
  # The checkout first on the path: the tests import this tree's rx150_env, not an install.
  if MUJOCO_GL=${MUJOCO_GL:-egl} PYTHONPATH=$PWD "$venv/bin/python" -m pytest -n 2 -q \
      -p no:cacheprovider "${CORE_TESTS[@]}"; then
    result=passed
  else
    result=FAILED; failed+=("$pair")
  fi
  end=$(date +%s)
  summary+=("Python $py + MuJoCo $mj: $result (set-up $((built - start)) s, tests $((end - built)) s)")
done

echo "compat summary:"
printf '  %s\n' "${summary[@]}" ${skipped[@]+"${skipped[@]/#/skipped (no Python): }"}
if [ ${#failed[@]} -gt 0 ]; then
  exit 1
fi
if [ ${#skipped[@]} -gt 0 ] && [ "${RX150_COMPAT_STRICT:-0}" = 1 ]; then
  echo "compat: RX150_COMPAT_STRICT=1 and a pair was skipped" >&2
  exit 1
fi
