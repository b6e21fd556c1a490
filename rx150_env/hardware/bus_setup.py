"""Bus set-up checked at connect: the USB adapter's latency timer and the servos' firmware.

* **Latency timer**: a U2D2 is an FTDI USB-serial adapter, which holds received bytes for its
  latency timer (16 ms as shipped) before passing them on; every reply then takes 16 ms or
  more, which starves a 100 Hz loop (six servos sampled every 10 ms). Linux shows it in
  ``/sys/bus/usb-serial/devices/<tty>/latency_timer``; Interbotix's udev rule sets 1 ms.
* **Firmware**: the time-based profile (Drive Mode bit 2, which the RX150's arm group runs in)
  needs firmware V42 or later (e-Manual, Drive Mode); an older servo reads Profile_Velocity 2000
  as a speed, not as 2000 ms.

Pure apart from reading the sysfs file.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = [
    "SYSFS_USB_SERIAL",
    "MAX_LATENCY_TIMER_MS",
    "MIN_FIRMWARE",
    "latency_timer",
    "latency_problem",
    "firmware_problems",
]

#: Where Linux lists USB-serial adapters.
SYSFS_USB_SERIAL = Path("/sys/bus/usb-serial/devices")
#: The longest latency timer (ms) that leaves a 100 Hz loop its time.
MAX_LATENCY_TIMER_MS = 4
#: The first firmware with the time-based profile.
MIN_FIRMWARE = 42


def latency_timer(port: str, sysfs: Path = SYSFS_USB_SERIAL) -> tuple[int, Path] | None:
    """The latency timer (ms) of ``port``'s USB-serial adapter and its sysfs file; None where
    the port is no USB-serial adapter (a pty, a native UART) or the file cannot be read."""
    tty = os.path.basename(os.path.realpath(port))
    path = Path(sysfs) / tty / "latency_timer"
    try:
        return int(path.read_text().strip()), path
    except (OSError, ValueError):
        return None


def latency_problem(port: str, sysfs: Path = SYSFS_USB_SERIAL) -> str | None:
    """A one-line warning with the fix if the adapter's latency timer is too long, else None."""
    found = latency_timer(port, sysfs)
    if found is None or found[0] <= MAX_LATENCY_TIMER_MS:
        return None
    value, path = found
    return (
        f"the USB adapter of {port} holds replies for {value} ms (latency timer; a U2D2 ships at "
        f"16 ms), which starves the 100 Hz loop: set 1 ms with `echo 1 | sudo tee {path}` (or "
        'the udev rule ATTR{device/latency_timer}="1", as Interbotix\'s 99-interbotix-udev.rules)'
    )


def firmware_problems(firmware: dict[int, tuple[str, int]]) -> list[str]:
    """One entry per servo whose firmware predates the time-based profile.

    Args:
        firmware: servo ID -> (joint, firmware version).
    """
    return [
        f"servo {sid} ({joint}) has firmware V{fw}; the time-based profile needs V{MIN_FIRMWARE} "
        "or later"
        for sid, (joint, fw) in sorted(firmware.items())
        if fw < MIN_FIRMWARE
    ]
