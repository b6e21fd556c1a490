# The two commands of the README. Each runs the (idempotent) set-up first.
.PHONY: setup baseline test bench

setup:
	bash scripts/setup.sh

baseline: setup
	MUJOCO_GL=$${MUJOCO_GL:-egl} .venv/bin/rx150 baseline

test: setup
	MUJOCO_GL=$${MUJOCO_GL:-egl} RX150_RUN_SLOW=1 .venv/bin/python -m pytest -n 2 -q

bench: setup
	.venv/bin/python benchmarks/run_all.py
