"""Shared test set-up: a headless OpenGL backend for MuJoCo, and torch imported first.

This runs before any test module imports ``mujoco``, which matters twice over:

* MuJoCo picks its GL backend from ``MUJOCO_GL`` when it is first imported, and a backend whose
  libraries are missing can make ``import mujoco`` itself fail (``MUJOCO_GL=osmesa`` without
  libOSMesa raises inside PyOpenGL). So the backend is chosen here, by probing each candidate in
  a throw-away subprocess: ``egl`` first, then ``osmesa``. A value already set by the user is
  respected (and probed too, so that a broken one skips the rendering tests with its reason).
* Creating a Mesa GL context and only then importing torch segfaults inside
  ``torch._dynamo``'s import; importing torch first works. So torch is imported here, at once.

Tests that render take the ``gl_backend`` fixture, which skips them with the probe's reason
when no backend can create a context.

The session works in a temporary folder of its own (removed at the end), not in the
repository: MuJoCo writes every warning (a diverging simulation, which several tests provoke on
purpose) to ``MUJOCO_LOG.TXT`` in the working folder, and a command run with its default
output path would write there too. ``SB3_LOGDIR`` points Stable-Baselines3's default logger
there as well (it otherwise leaves an empty ``SB3-<date>`` folder in the system temp folder on
every ``learn``). Tests find the repository through ``__file__``, never the working folder.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile

import pytest

try:  # before anything can create a GL context (see the module docstring)
    import torch

    torch.set_num_threads(1)  # the test machines have 2 shared cores
except ImportError:  # torch is only needed by the SB3 tests, which import it themselves
    torch = None

_PROBE = "import mujoco; c = mujoco.GLContext(16, 16); c.make_current(); c.free(); print('ok')"
_CANDIDATES = ("egl", "osmesa")


def _probe(backend: str) -> str | None:
    """None if ``MUJOCO_GL=backend`` creates a context in a fresh interpreter, else why not."""
    env = {**os.environ, "MUJOCO_GL": backend}
    env.pop("PYOPENGL_PLATFORM", None)  # mujoco sets it to match the backend
    try:
        res = subprocess.run(
            [sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=120
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"{backend}: {exc}"
    if res.returncode == 0 and res.stdout.strip().endswith("ok"):
        return None
    last = (res.stderr.strip().splitlines() or [f"exit code {res.returncode}"])[-1]
    return f"{backend}: {last}"


def _choose_backend() -> tuple[str | None, str]:
    """(working backend or None, explanation); sets ``MUJOCO_GL`` as a side effect."""
    user = os.environ.get("MUJOCO_GL")
    if user:
        why = _probe(user)
        return (user, f"MUJOCO_GL={user} (set by the user)") if why is None else (None, why)
    failures = []
    for backend in _CANDIDATES:
        why = _probe(backend)
        if why is None:
            os.environ["MUJOCO_GL"] = backend
            return backend, f"MUJOCO_GL={backend} (probed)"
        failures.append(why)
    # Nothing works: make `import mujoco` safe (no GL at all) and let rendering tests skip.
    os.environ["MUJOCO_GL"] = "disable"
    return None, "no headless OpenGL backend works here: " + "; ".join(failures)


GL_BACKEND, GL_REASON = _choose_backend()


@pytest.fixture(scope="session", autouse=True)
def _session_workdir():
    """Work in a folder of the session's own (see the module docstring). A fixture, not
    ``pytest_configure``: collection (xdist's workers too) still resolves paths from where
    pytest was started."""
    back = os.getcwd()
    workdir = tempfile.mkdtemp(prefix="rx150-tests-")
    old_sb3 = os.environ.get("SB3_LOGDIR")
    os.environ["SB3_LOGDIR"] = os.path.join(workdir, "sb3")
    os.chdir(workdir)
    try:
        yield workdir
    finally:
        os.chdir(back)
        if old_sb3 is None:
            os.environ.pop("SB3_LOGDIR", None)
        else:
            os.environ["SB3_LOGDIR"] = old_sb3
        shutil.rmtree(workdir, ignore_errors=True)


def pytest_report_header(config: pytest.Config) -> str:
    return f"rx150-env rendering: {GL_REASON}"


@pytest.fixture(scope="session")
def gl_backend() -> str:
    """The working ``MUJOCO_GL`` backend; skips the test when there is none."""
    if GL_BACKEND is None:
        pytest.skip(
            f"rendering needs a headless OpenGL backend; {GL_REASON}. Install libegl1 "
            "(MUJOCO_GL=egl) or libosmesa6 (MUJOCO_GL=osmesa), as scripts/setup.sh does"
        )
    return GL_BACKEND


@pytest.fixture
def sigint_raises():
    """SIGINT raises KeyboardInterrupt in this test however the suite was started: a shell that
    ignores SIGINT (``nohup``, ``&`` in a script) hands the ignored signal to pytest, and Python
    then installs no handler of its own."""
    import signal

    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)
