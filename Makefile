# The two commands of the README. Each runs the (idempotent) set-up first.
.PHONY: setup setup-lerobot baseline test test-lerobot test-compat bench

setup:
	bash scripts/setup.sh

# LeRobot (datasets, the lerobot_env_rx150 and lerobot_robot_rx150 plugins, lerobot-train/-eval,
# lerobot-replay/-rollout on the real arm) in its own environment,
# .venv-lerobot (Python 3.12, lerobot 0.6.1): see docs/lerobot.md.
setup-lerobot:
	bash scripts/setup_lerobot.sh

baseline: setup
	MUJOCO_GL=$${MUJOCO_GL:-egl} .venv/bin/rx150 baseline --overwrite

# The reference and determinism tests under two OpenBLAS kernels (a fresh machine may pick either;
# float results differ in the last bits between kernels, and these tests must hold on any), then
# the full suite on the machine's own kernel (--dist loadgroup: the MuJoCo Warp tests, one xdist
# group, compile their kernels in one worker).
KERNEL_TESTS = fingerprint or identical or determinis
#: The interpreters of the two environments (a test of this file names stand-ins).
PY ?= .venv/bin/python
PY_LEROBOT ?= .venv-lerobot/bin/python
#: Said when the main suite fails: make stops there, and the LeRobot tests never run.
NOT_RUN = echo "make test: the suite above failed, so the LeRobot tests (make test-lerobot, in .venv-lerobot) and the compatibility job (make test-compat) did not run; run them on their own" >&2; exit 1
test: setup
	for k in Haswell Prescott; do \
	  echo "reference and determinism tests, OPENBLAS_CORETYPE=$$k"; \
	  OPENBLAS_CORETYPE=$$k MUJOCO_GL=$${MUJOCO_GL:-egl} $(PY) -m pytest -n 2 -q \
	    -p no:cacheprovider -k "$(KERNEL_TESTS)" || { $(NOT_RUN); }; \
	done
	MUJOCO_GL=$${MUJOCO_GL:-egl} RX150_RUN_SLOW=1 $(PY) -m pytest -n 2 --dist loadgroup -q \
	  -p no:cacheprovider || { $(NOT_RUN); }
	$(MAKE) test-compat
	$(MAKE) test-lerobot

# The tests that need LeRobot (marked `lerobot`; they skip in .venv), in .venv-lerobot.
LEROBOT_TESTS = tests/demos/test_lerobot_dataset.py tests/demos/test_lerobot_env.py tests/demos/test_teleop.py \
  tests/demos/test_lerobot_policy.py tests/viewer/test_viewer_lerobot.py \
  tests/lerobot_env_rx150 tests/lerobot_robot_rx150
test-lerobot: setup-lerobot
	MUJOCO_GL=$${MUJOCO_GL:-egl} HF_HUB_OFFLINE=1 \
	  $(PY_LEROBOT) -m pytest -n 2 --dist loadgroup -q -p no:cacheprovider -m lerobot \
	  $(LEROBOT_TESTS)

# The core tests (envs, fingerprints, arm, missions, sim, logs) on the newest supported Python +
# MuJoCo (3.13 + 4.2.0; the oldest, 3.11 + 4.0.1, is .venv, where the whole suite runs), in a
# venv of its own under .venv-compat that the script builds on a cold machine (no torch; README,
# "Supported versions").
test-compat:
	MUJOCO_GL=$${MUJOCO_GL:-egl} bash scripts/compat_check.sh

bench: setup
	.venv/bin/python benchmarks/run_all.py
