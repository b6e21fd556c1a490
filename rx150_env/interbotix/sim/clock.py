"""Simulated time for scripts that drive simulated arms: lockstep or real time.

**Lockstep** (default): simulated time moves only inside ``sleep`` (the API's own blocking waits
and, under ``rx150 run-script``, the script's ``time.sleep``, ``rospy.sleep`` and the ROS 2
clock's ``sleep_for``). A sleep of ``s`` seconds runs the physics of every driver forward by
``s`` as fast as the CPU allows and fires the timers that fall due (the gripper's 50 Hz limit
check) at their simulated times. ``now()`` is the exact sum of the sleeps; the physics follows
it to the nearest physics step (2 ms; 1 ms on the desk scene). Same script, same sleeps: the
same bytes in every log.

**Real time**: a background thread steps the physics at wall-clock speed (and syncs a passive
MuJoCo viewer when one is attached); ``sleep`` is the real ``time.sleep``.

``patch_time()`` swaps ``time.sleep`` for the clock's sleep (so ``from time import sleep`` in a
script run afterwards gets it too); ``time.time`` and ``time.monotonic`` stay the wall clock.
Lockstep assumes one thread sleeping at a time: sleeps from several threads run one after the
other (their simulated waits add up); use real time for threaded scripts.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time as _time
from collections.abc import Callable, Iterator
from typing import Any

from rx150_env.errors import ConfigError, check_number

__all__ = ["SimClock", "SimTimeLimit", "REAL_SLEEP"]

#: The real ``time.sleep``, kept before any patching.
REAL_SLEEP = _time.sleep


class SimTimeLimit(BaseException):
    """Simulated time passed ``max_sim_time``: the script is stopped.

    A ``BaseException`` (like ``KeyboardInterrupt``) so that a script's ``except Exception``
    cannot swallow it and loop on.
    """


class _Timer:
    def __init__(self, period: float, callback: Callable[[], Any], start: float) -> None:
        self.period = period
        self.callback = callback
        self.start = start
        self.count = 1
        self.next = start + period  # start + count * period: no drift from repeated sums
        self.cancelled = False

    def advance(self) -> None:
        self.count += 1
        self.next = self.start + self.count * self.period

    def cancel(self) -> None:
        self.cancelled = True


class SimClock:
    """The clock shared by every simulated driver of one session.

    Args:
        realtime: Step physics at wall-clock speed in a background thread.
        max_sim_time: Stop (``SimTimeLimit``) when a sleep would pass this simulated time (s).
    """

    def __init__(self, realtime: bool = False, max_sim_time: float = 3600.0) -> None:
        max_sim_time = check_number(max_sim_time, "max_sim_time", 0.0, low_open=True, unit="s")
        self.realtime = bool(realtime)
        self.max_sim_time = float(max_sim_time)
        self.drivers: list[Any] = []
        self._timers: list[_Timer] = []
        self._now = 0.0
        self._lock = threading.RLock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._wall0 = 0.0
        self.viewer: Any = None
        self.error: BaseException | None = None

    def add_driver(self, driver: Any) -> None:
        """Step ``driver`` (anything with ``advance_to(t)``) with this clock from now on."""
        with self._lock:
            driver.advance_to(self._now)
            self.drivers.append(driver)

    def now(self) -> float:
        """Simulated time (s)."""
        if self.realtime and self._thread is not None:
            return min(_time.monotonic() - self._wall0, self.max_sim_time)
        return self._now

    def add_timer(self, period: float, callback: Callable[[], Any]) -> _Timer:
        """Call ``callback`` every ``period`` simulated seconds; the handle has ``cancel()``."""
        period = check_number(period, "timer period", 0.0, low_open=True, unit="s")
        with self._lock:
            timer = _Timer(period, callback, self.now())
            self._timers.append(timer)
            return timer

    def _run_until(self, target: float) -> None:
        """Advance every driver to ``target``, firing timers at their times (lockstep core)."""
        while True:
            self._timers = [t for t in self._timers if not t.cancelled]
            due = min((t.next for t in self._timers), default=math.inf)
            step_to = min(due, target)
            for d in self.drivers:
                d.advance_to(step_to)
            self._now = max(self._now, step_to)
            if due > target:
                return
            for t in list(self._timers):
                if t.next <= step_to and not t.cancelled:
                    t.advance()
                    t.callback()

    def sleep(self, seconds: float) -> None:
        """Wait ``seconds`` of simulated time (lockstep: run the physics; real time: sleep)."""
        s = float(seconds)
        if math.isnan(s) or s < 0:
            raise ValueError("sleep length must be non-negative")  # time.sleep's own message
        if math.isinf(s):
            raise ConfigError(f"sleep length must be a finite number of seconds; got {seconds!r}")
        if self.realtime:
            if self.error is not None:
                raise self.error
            if self.now() + s > self.max_sim_time:
                REAL_SLEEP(max(0.0, self.max_sim_time - self.now()))
                raise SimTimeLimit(f"simulated time reached max_sim_time = {self.max_sim_time:g} s")
            REAL_SLEEP(s)
            return
        with self._lock:
            target = self._now + s
            if target > self.max_sim_time:
                self._run_until(self.max_sim_time)
                raise SimTimeLimit(
                    f"simulated time reached max_sim_time = {self.max_sim_time:g} s "
                    "(raise it with --max-sim-time)"
                )
            self._run_until(target)

    # ----- real time ---------------------------------------------------------------------
    def start(self) -> None:
        """Start the real-time physics thread (no-op in lockstep)."""
        if not self.realtime or self._thread is not None:
            return
        self._wall0 = _time.monotonic() - self._now
        self._thread = threading.Thread(target=self._loop, name="rx150-physics", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        last_sync = 0.0
        try:
            while not self._stop.is_set():
                target = min(_time.monotonic() - self._wall0, self.max_sim_time)
                with self._lock:
                    self._run_until(target)
                if self.viewer is not None and _time.monotonic() - last_sync > 1 / 60:
                    if not self.viewer.is_running():
                        self.viewer = None
                    else:
                        for d in self.drivers[:1]:
                            with d.lock:
                                self.viewer.sync()
                    last_sync = _time.monotonic()
                REAL_SLEEP(0.001)
        except BaseException as exc:  # surfaced to the script at its next sleep
            self.error = exc

    def close(self) -> None:
        """Stop the real-time thread and close the viewer."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self.viewer is not None:
            with contextlib.suppress(Exception):
                self.viewer.close()
            self.viewer = None

    @contextlib.contextmanager
    def patch_time(self) -> Iterator[None]:
        """Within the block, ``time.sleep`` is this clock's sleep (lockstep only)."""
        if self.realtime:
            yield
            return
        _time.sleep = self.sleep
        try:
            yield
        finally:
            _time.sleep = REAL_SLEEP
