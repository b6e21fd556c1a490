"""One process per serial port: an exclusive lock, as serial tools take one.

``PortLock(port).acquire()`` takes two locks before the port is used:

* ``flock(LOCK_EX | LOCK_NB)`` on the device itself, on a file descriptor of its own (the SDK
  reopens the port on every baud rate change, which would drop a lock on its descriptor). This
  is the lock pyserial takes with ``exclusive=True``, so other tools that take it conflict too.
* A UUCP-style lock file ``LCK..<device>`` holding the holder's pid (ten digits and a newline,
  the convention of minicom, picocom and lockdev), in ``/var/lock`` where it is writable,
  else in the temporary directory. A lock file whose pid is no longer running is stale and
  removed. It is created beside its final name and linked into place, so two openers never
  both win.

A second opener is refused with a ``ConfigError`` naming the holder's pid (from the lock
file, or from ``/proc/*/fd`` where the holder is a tool that takes only the device lock).
Both locks go when the holder releases them or exits.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import tempfile
from pathlib import Path

from rx150_env.errors import ConfigError

__all__ = ["PortLock", "lock_dir", "lock_file"]

_LOCK_DIRS = ("/var/lock", "/run/lock")


def lock_dir() -> Path:
    """Where lock files go: ``/var/lock`` (or ``/run/lock``) if writable, else the temp dir."""
    for d in _LOCK_DIRS:
        if os.path.isdir(d) and os.access(d, os.W_OK):
            return Path(d)
    return Path(tempfile.gettempdir())


def lock_file(port: str, directory: Path | None = None) -> Path:
    """The lock file of ``port``: ``LCK..ttyUSB0`` (``/dev/pts/7``: ``LCK..pts_7``)."""
    real = os.path.realpath(port)
    name = real[len("/dev/") :] if real.startswith("/dev/") else real.lstrip("/")
    return (directory or lock_dir()) / f"LCK..{name.replace('/', '_')}"


def _alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _read_pid(path: Path) -> int | None:
    try:
        text = path.read_text(errors="replace").strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def _openers(port: str) -> list[int]:
    """Pids (other than ours) with ``port`` open, from ``/proc/*/fd`` (where readable)."""
    real = os.path.realpath(port)
    pids = []
    for entry in Path("/proc").iterdir() if Path("/proc").is_dir() else ():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        with contextlib.suppress(OSError):
            for fd in (entry / "fd").iterdir():
                with contextlib.suppress(OSError):
                    if os.readlink(fd) == real:
                        pids.append(int(entry.name))
                        break
    return pids


class PortLock:
    """The exclusive lock of one serial port (see the module docstring).

    Args:
        port: The device (``/dev/ttyUSB0``, a simulated chain's ``/dev/pts/N``).
        directory: Where the lock file goes (default ``lock_dir()``).
    """

    def __init__(self, port: str, directory: Path | None = None) -> None:
        self.port = str(port)
        self.path = lock_file(self.port, directory)
        self._fd = -1
        self._own_file = False

    @property
    def held(self) -> bool:
        """Whether this object holds the lock."""
        return self._fd >= 0

    def _refuse(self, pid: int | None) -> ConfigError:
        who = f"process {pid}" if pid else "another process"
        return ConfigError(
            f"port {self.port} is in use by {who} (one process per port: stop it first, or "
            f"wait for it to end; lock file {self.path})"
        )

    def acquire(self) -> PortLock:
        """Take both locks, or raise ``ConfigError`` naming the holder (nothing is sent)."""
        if self.held:
            return self
        try:
            fd = os.open(self.port, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        except OSError as exc:
            raise ConfigError(f"port {self.port!r} cannot be opened: {exc}") from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise ConfigError(f"port {self.port!r} cannot be locked: {exc}") from exc
            pid = _read_pid(self.path)
            if pid is None or not _alive(pid):
                pid = next(iter(_openers(self.port)), None)
            raise self._refuse(pid) from None
        try:
            self._take_file()
        except BaseException:
            os.close(fd)
            raise
        self._fd = fd
        return self

    def _take_file(self) -> None:
        tmp = self.path.with_name(f"{self.path.name}.{os.getpid()}.tmp")
        try:
            tmp.write_text(f"{os.getpid():>10}\n")
        except OSError:
            return  # no writable lock directory: the device lock alone holds
        try:
            for _ in range(2):
                try:
                    os.link(tmp, self.path)
                    self._own_file = True
                    return
                except FileExistsError:
                    # The device lock is ours, so the file is stale unless its pid is a tool
                    # that takes only lock files and has the port open (minicom, picocom).
                    pid = _read_pid(self.path)
                    if (pid is not None and pid != os.getpid() and _alive(pid)
                            and pid in _openers(self.port)):  # fmt: skip
                        raise self._refuse(pid) from None
                    with contextlib.suppress(FileNotFoundError):
                        self.path.unlink()  # stale: its holder is gone
                except OSError:
                    return
            raise self._refuse(_read_pid(self.path))
        finally:
            with contextlib.suppress(OSError):
                tmp.unlink()

    def release(self) -> None:
        """Drop both locks (the lock file only if it is still this process's)."""
        if self._own_file:
            if _read_pid(self.path) == os.getpid():
                with contextlib.suppress(OSError):
                    self.path.unlink()
            self._own_file = False
        if self._fd >= 0:
            with contextlib.suppress(OSError):
                os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> PortLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()
