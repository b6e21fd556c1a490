# The two commands of the README. Each runs the (idempotent) set-up first.
.PHONY: setup baseline test bench

setup:
	bash scripts/setup.sh

baseline: setup
	MUJOCO_GL=$${MUJOCO_GL:-egl} .venv/bin/rx150 baseline --overwrite

# The reference and determinism tests under two OpenBLAS kernels (a fresh machine may pick either;
# float results differ in the last bits between kernels, and these tests must hold on any), then
# the full suite on the machine's own kernel (--dist loadgroup: the MuJoCo Warp tests, one xdist
# group, compile their kernels in one worker).
KERNEL_TESTS = fingerprint or identical or determinis
test: setup
	for k in Haswell Prescott; do \
	  echo "reference and determinism tests, OPENBLAS_CORETYPE=$$k"; \
	  OPENBLAS_CORETYPE=$$k MUJOCO_GL=$${MUJOCO_GL:-egl} .venv/bin/python -m pytest -n 2 -q \
	    -p no:cacheprovider -k "$(KERNEL_TESTS)" || exit 1; \
	done
	MUJOCO_GL=$${MUJOCO_GL:-egl} RX150_RUN_SLOW=1 .venv/bin/python -m pytest -n 2 --dist loadgroup -q \
	  -p no:cacheprovider

bench: setup
	.venv/bin/python benchmarks/run_all.py
