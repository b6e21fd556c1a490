"""``rx150 hw``: the Dynamixel bus of a real (or simulated) RX150, without ROS."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable

_PORT_HELP = "the U2D2's serial port (/dev/ttyUSB0, /dev/ttyDXL) or rx150 hw simulate's /dev/pts/N"


def _cmd_scan(args: argparse.Namespace) -> int:
    from rx150_env.hardware.control_table import MODEL_NAMES
    from rx150_env.hardware.driver import scan
    from rx150_env.hardware.rx150 import MOTORS

    found = scan(args.port, args.baudrate, latency_ms=args.latency_ms)
    want = {m.id: m for m in MOTORS}
    print(f"{'id':>3}  {'model':<16} {'firmware':>8}  RX150 config")
    for sid, (model, fw) in found.items():
        m = want.get(sid)
        verdict = (
            "-" if m is None else (m.name if m.model_number == model else f"{m.name}: WRONG MODEL")
        )
        print(f"{sid:>3}  {model:>5} {MODEL_NAMES.get(model, '?'):<10} {fw:>8}  {verdict}")
    missing = [f"{m.id} ({m.name})" for m in MOTORS if m.id not in found]
    print(f"{len(found)} servo(s) on {args.port} at {args.baudrate} bps"
          + (f"; missing for an RX150: {', '.join(missing)}" if missing else ""))  # fmt: skip
    return 0 if found else 1


def _driver(args: argparse.Namespace):  # noqa: ANN202
    from rx150_env.hardware.driver import RX150Driver

    drv = RX150Driver(args.port, args.baudrate, latency_ms=args.latency_ms)
    drv.open()
    return drv


def _cmd_ping(args: argparse.Namespace) -> int:
    from rx150_env.errors import ServoError
    from rx150_env.hardware.control_table import MODEL_NAMES

    drv = _driver(args)
    code = 0
    try:
        for sid in args.ids or list(drv.ids):
            try:
                model, fw = drv.ping(sid)
                print(f"{sid:>3}  model {model} ({MODEL_NAMES.get(model, '?')}), firmware {fw}")
            except ServoError as exc:
                print(f"{sid:>3}  {exc}")
                code = 1
    finally:
        drv.close(torque_off=False)
    return code


def _cmd_read(args: argparse.Namespace) -> int:
    drv = _driver(args)
    try:
        print(f"{'id':>3} {'joint':<13} {'model':<11} {'fw':>3} {'mode':<9} {'torque':<6} "
              f"{'pos rad':>8} {'temp C':>6} {'volt V':>6}  hardware error")  # fmt: skip
        for sid in args.ids or list(drv.ids):
            s = drv.info(sid)
            print(f"{s.id:>3} {s.joint or '-':<13} {s.model:<11} {s.firmware:>3} "
                  f"{s.operating_mode:<9} {'on' if s.torque else 'off':<6} {s.position:>8.4f} "
                  f"{s.temperature:>6} {s.voltage:>6.1f}  "
                  f"{', '.join(s.hardware_error) or '-'}")  # fmt: skip
    finally:
        drv.close(torque_off=False)
    return 0


def _cmd_reboot(args: argparse.Namespace) -> int:
    drv = _driver(args)
    try:
        drv.reboot(args.joints, torque=False)
        print(f"rebooted {', '.join(args.joints)} (torque off; errors cleared)")
    finally:
        drv.close(torque_off=False)
    return 0


def _cmd_torque(args: argparse.Namespace) -> int:
    """``rx150 hw torque off|on PORT [JOINT ...]``: the owner's switch (a run that ended with
    ``--on-exit hold`` leaves the torque on)."""
    drv = _driver(args)
    joints = args.joints or None
    try:
        drv.torque(args.state == "on", joints)
        which = ", ".join(args.joints) if args.joints else "every servo"
        note = " (the arm is no longer held: support it)" if args.state == "off" else ""
        print(f"torque {args.state} on {which}{note}")
    finally:
        drv.close(torque_off=False)
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from rx150_env.hardware.chain_sim import SIM_LATENCY_MS, SimulatedChain

    with SimulatedChain(record=False) as chain:
        print(chain.port, flush=True)
        print(f"rx150 hw simulate: six RX150 servos (IDs 1-6, 1 Mbps, Protocol 2.0) on "
              f"{chain.port}; Ctrl-C stops. Its replies come from a thread: give its users "
              f"--latency-ms {SIM_LATENCY_MS:g} (RX150Driver(latency_ms={SIM_LATENCY_MS:g})), "
              f"or a busy CPU reads as a silent servo", file=sys.stderr, flush=True)  # fmt: skip
        try:
            deadline = None if args.seconds is None else time.monotonic() + args.seconds
            while deadline is None or time.monotonic() < deadline:
                time.sleep(0.2)
                if chain.error is not None:
                    raise chain.error
        except KeyboardInterrupt:
            pass
    return 0


def latency_arg(p: argparse.ArgumentParser, prefix: str = "") -> None:
    """The ``--latency-ms`` option (``RX150Driver``'s ``latency_ms``)."""
    from rx150_env.hardware.driver import DEFAULT_LATENCY_MS

    p.add_argument(
        "--latency-ms", type=float, default=DEFAULT_LATENCY_MS, metavar="MS",
        help=f"{prefix}the port's latency the reply timeouts allow for (default "
        f"{DEFAULT_LATENCY_MS:g}: a U2D2; rx150 hw simulate's chain: 250)",
    )  # fmt: skip


def add_parsers(sub: argparse._SubParsersAction, handlers: dict[str, Callable]) -> None:
    """Add ``hw`` and its subcommands to ``sub`` and their handlers to ``handlers``."""
    hw = sub.add_parser(
        "hw", help="the RX150's Dynamixel bus without ROS: scan, ping, read, simulate"
    )
    hw_sub = hw.add_subparsers(
        dest="hw_command", metavar="HW_COMMAND", required=True, help="scan, ping, read or simulate"
    )

    def port_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("port", help=_PORT_HELP)
        p.add_argument("--baudrate", type=int, default=1_000_000, help="bps (default 1000000)")
        latency_arg(p)

    p = hw_sub.add_parser("scan", help="broadcast ping: every servo on the bus and its model")
    port_args(p)
    p.set_defaults(hw_handler=_cmd_scan)
    p = hw_sub.add_parser("ping", help="ping servos (default: the RX150's IDs 1-6)")
    port_args(p)
    p.add_argument("ids", nargs="*", type=int, help="servo IDs")
    p.set_defaults(hw_handler=_cmd_ping)
    p = hw_sub.add_parser(
        "read", help="model, firmware, mode, torque, position, temperature, voltage, errors"
    )
    port_args(p)
    p.add_argument("ids", nargs="*", type=int, help="servo IDs (default 1-6)")
    p.set_defaults(hw_handler=_cmd_read)
    p = hw_sub.add_parser("reboot", help="reboot servos after a hardware error (torque stays off)")
    port_args(p)
    p.add_argument("joints", nargs="+", help="joint names (waist ... gripper)")
    p.set_defaults(hw_handler=_cmd_reboot)
    p = hw_sub.add_parser(
        "torque", help="switch the torque off (or on) on every servo or the named joints"
    )
    p.add_argument("state", choices=["off", "on"], help="off: the arm falls unless supported")
    port_args(p)
    p.add_argument("joints", nargs="*", help="joint names (default: all six)")
    p.set_defaults(hw_handler=_cmd_torque)
    p = hw_sub.add_parser(
        "simulate", help="a simulated RX150 servo chain on a pseudo-terminal: prints its port"
    )
    p.add_argument("--seconds", type=float, help="stop after this long (default: until Ctrl-C)")
    p.set_defaults(hw_handler=_cmd_simulate)
    handlers["hw"] = lambda args: args.hw_handler(args)
