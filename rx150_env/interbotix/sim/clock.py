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
Once ``max_sim_time`` is reached the clock is **stopped** for good (``stopped``): every later
sleep raises ``SimTimeLimit`` at once without advancing anything, and the ROS stand-ins report
shutdown (``rospy.is_shutdown()`` True, ``rclpy.ok()`` False), so a loop that catches every
exception still cannot run the physics past the limit (``stop`` does the same on request: the
runner stops the clock when a script's main part has ended but a thread of it runs on).

Lockstep assumes one thread sleeping at a time: sleeps from several threads run one after the
other (their simulated waits add up); use real time for threaded scripts.
"""

from __future__ import annotations

import contextlib
import math
import numbers
import threading
import time as _time
from collections.abc import Callable, Iterator
from typing import Any

from rx150_env.errors import check_number

__all__ = ["SimClock", "SimTimeLimit", "REAL_SLEEP"]

#: The real ``time.sleep``, kept before any patching.
REAL_SLEEP = _time.sleep


class SimTimeLimit(BaseException):
    """Simulated time passed ``max_sim_time``: the script is stopped.

    A ``BaseException`` (like ``KeyboardInterrupt``) so that a script's ``except Exception``
    cannot swallow it and loop on.
    """


def _sleep_length(seconds: Any) -> float:
    """A sleep length as ``time.sleep`` takes it: a real number (bool included, as Python's
    ``time.sleep(True)``), refused with ``time.sleep``'s error types otherwise."""
    if hasattr(seconds, "__index__") and not isinstance(seconds, numbers.Real):
        seconds = seconds.__index__()
    if not isinstance(seconds, numbers.Real):
        raise TypeError(
            f"sleep length must be a number of seconds; got {type(seconds).__name__} {seconds!r}"
        )
    s = float(seconds)
    if math.isnan(s) or s < 0:
        raise ValueError("sleep length must be non-negative")  # time.sleep's own message
    # The project's one number check (finite): its message names the field and range.
    return float(check_number(s, "sleep length", 0.0, unit="s"))


class _Timer:
    def __init__(
        self, period: float, callback: Callable[[], Any], start: float, oneshot: bool = False
    ) -> None:
        self.period = period
        self.callback = callback
        self.start = start
        self.count = 1
        self.next = start + period  # start + count * period: no drift from repeated sums
        self.cancelled = False
        self.oneshot = oneshot

    def advance(self) -> None:
        self.count += 1
        self.next = self.start + self.count * self.period
        if self.oneshot:
            self.cancelled = True

    def cancel(self) -> None:
        self.cancelled = True

    shutdown = cancel  # rospy.Timer's name

    def is_canceled(self) -> bool:
        return self.cancelled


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
        #: Why the clock stopped (None: running); see ``stop``.
        self.stop_reason: str | None = None
        #: ``time.monotonic()`` when it stopped.
        self.stopped_at: float | None = None
        #: Whether it stopped because a sleep reached ``max_sim_time``.
        self.limit_reached = False
        #: Called (from the real-time thread) with the error that stopped it: a driver's
        #: fault (``rx150 run-script`` stops the script there).
        self.on_error: Callable[[BaseException], Any] | None = None

    @property
    def stopped(self) -> bool:
        """Whether the clock stopped (``max_sim_time`` reached, or ``stop`` called)."""
        return self.stop_reason is not None

    def stop(self, reason: str) -> None:
        """Stop simulated time for good: every later ``sleep`` raises ``SimTimeLimit(reason)``."""
        if self.stop_reason is None:
            self.stop_reason = reason
            self.stopped_at = _time.monotonic()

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

    def add_timer(
        self, period: float, callback: Callable[[], Any], oneshot: bool = False
    ) -> _Timer:
        """Call ``callback`` every ``period`` simulated seconds (once if ``oneshot``); the
        handle has ``cancel()``."""
        period = check_number(period, "timer period", 0.0, low_open=True, unit="s")
        with self._lock:
            timer = _Timer(period, callback, self.now(), oneshot)
            self._timers.append(timer)
            return timer

    def next_timer_due(self) -> float:
        """Simulated time at which the next live timer fires (``inf`` if none)."""
        with self._lock:
            return min((t.next for t in self._timers if not t.cancelled), default=math.inf)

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
        """Wait ``seconds`` of simulated time (lockstep: run the physics; real time: sleep).

        Raises:
            TypeError: ``seconds`` is not a number (as ``time.sleep``; ``"1"`` included).
            ValueError: negative or NaN (``time.sleep``'s message), or infinite.
            SimTimeLimit: the sleep would pass ``max_sim_time``, or the clock has stopped.
        """
        s = _sleep_length(seconds)
        if self.realtime and self.error is not None:  # a driver's fault stopped the clock
            raise self.error
        if self.stop_reason is not None:  # nothing advances once stopped
            raise SimTimeLimit(self.stop_reason)
        limit = (
            f"simulated time reached max_sim_time = {self.max_sim_time:g} s "
            "(raise it with --max-sim-time)"
        )
        if self.realtime:
            if self.error is not None:
                raise self.error
            if self.now() + s > self.max_sim_time:
                REAL_SLEEP(max(0.0, self.max_sim_time - self.now()))
                self.limit_reached = True
                self.stop(limit)
                raise SimTimeLimit(limit)
            REAL_SLEEP(s)
            return
        with self._lock:
            target = self._now + s
            if target > self.max_sim_time:
                self._run_until(self.max_sim_time)
                self.limit_reached = True
                self.stop(limit)
                raise SimTimeLimit(limit)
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
            self.stop(f"{type(exc).__name__}: {exc}")  # nothing runs on after a fault
            if self.on_error is not None:
                self.on_error(exc)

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
