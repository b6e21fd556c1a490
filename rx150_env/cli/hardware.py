"""``rx150 hw``: the Dynamixel bus of a real (or simulated) RX150, without ROS."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable

_PORT_HELP = "the U2D2's serial port (/dev/ttyUSB0, /dev/ttyDXL) or rx150 hw simulate's /dev/pts/N"


def _print_scan(found: dict[int, tuple[int, int]], port: str, bps: int) -> None:
    from rx150_env.hardware.control_table import MODEL_NAMES
    from rx150_env.hardware.rx150 import MOTORS

    want = {m.id: m for m in MOTORS}
    for sid, (model, fw) in found.items():
        m = want.get(sid)
        verdict = (
            "not an RX150 ID"
            if m is None
            else (m.name if m.model_number == model else f"{m.name}: WRONG MODEL")
        )
        print(
            f"{sid:>3}  {model:>5} {MODEL_NAMES.get(model, '?'):<10} {fw:>8}  {bps:>8}  {verdict}"
        )
    missing = [f"{m.id} ({m.name})" for m in MOTORS if m.id not in found]
    line = f"{len(found)} servo(s) on {port} at {bps} bps"
    if missing:
        line += f"; missing for an RX150: {', '.join(missing)}"
    if found and not set(found) & set(want):
        line += (
            "; none of them has an RX150 ID (1-6): renumbered servos? "
            f"rx150 hw restore {port} gives them the RX150's IDs"
        )
    print(line)


def _cmd_scan(args: argparse.Namespace) -> int:
    from rx150_env.hardware.driver import scan, scan_rates

    print(f"{'id':>3}  {'model':<16} {'firmware':>8}  {'bps':>8}  RX150 config")
    if args.all_rates:
        by_rate = scan_rates(args.port, latency_ms=args.latency_ms)
        for bps, found in by_rate.items():
            _print_scan(found, args.port, bps)
        if len(by_rate) > 1:
            print(f"servos answer at {len(by_rate)} rates: rx150 hw restore {args.port} moves "
                  "them all to 1000000 bps")  # fmt: skip
        if not by_rate:
            print(f"0 servos on {args.port} at any standard rate: check the power (12 V), the "
                  "cable (the U2D2's TTL port) and that this is the servos' port")  # fmt: skip
        return 0 if by_rate else 1
    found = scan(args.port, args.baudrate, latency_ms=args.latency_ms)
    _print_scan(found, args.port, args.baudrate)
    if not found:
        print(f"no servo answered at {args.baudrate} bps: servos at another rate answer "
              f"rx150 hw scan {args.port} --all-rates; else check the power and cable")  # fmt: skip
    return 0 if found else 1


def _driver(args: argparse.Namespace, read_only: bool = False):  # noqa: ANN202
    from rx150_env.hardware.driver import RX150Driver

    drv = RX150Driver(args.port, args.baudrate, latency_ms=args.latency_ms, read_only=read_only)
    drv.open()
    return drv


def _ids(args: argparse.Namespace) -> list[int]:
    from rx150_env.hardware.driver import check_servo_id

    return [check_servo_id(i) for i in args.ids or []]


def _cmd_ping(args: argparse.Namespace) -> int:
    from rx150_env.errors import ServoError
    from rx150_env.hardware.control_table import MODEL_NAMES

    ids = _ids(args)
    drv = _driver(args, read_only=True)  # a diagnostic: nothing is written
    code = 0
    try:
        for sid in ids or list(drv.ids):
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
    from rx150_env.errors import ServoError

    ids = _ids(args)
    drv = _driver(args, read_only=True)  # a fault switches nothing off, nothing is written
    code = 0
    try:
        print(f"{'id':>3} {'joint':<13} {'model':<11} {'fw':>3} {'mode':<9} {'torque':<6} "
              f"{'pos rad':>8} {'temp C':>6} {'volt V':>6} {'offset':>6}  "
              "hardware error")  # fmt: skip
        for sid in ids or list(drv.ids):
            try:
                s = drv.info(sid)
            except ServoError as exc:  # not read: nothing about it is shown as known
                print(f"{sid:>3} {drv.joint_of(sid) or '-':<13} not read: {exc}")
                code = 1
                continue
            torque = "?" if s.torque is None else ("on" if s.torque else "off")
            print(f"{s.id:>3} {s.joint or '-':<13} {s.model:<11} {s.firmware:>3} "
                  f"{s.operating_mode:<9} {torque:<6} {s.position:>8.4f} "
                  f"{s.temperature:>6} {s.voltage:>6.1f} {s.homing_offset:>6}  "
                  f"{', '.join(s.hardware_error) or '-'}")  # fmt: skip
            if s.torque is None:
                code = 1
    finally:
        drv.close(torque_off=False)
    return code


def _cmd_check(args: argparse.Namespace) -> int:
    from rx150_env.hardware.restore import check_chain_config

    report = check_chain_config(args.port, latency_ms=args.latency_ms)
    for line in report.problems:
        print(line)
    for d in report.differences:
        print(f"{d}" + ("" if d.kept else " (connect rewrites it)"))
    for line in report.notes:
        print(f"note: {line}")
    kept = sum(d.kept for d in report.differences)
    if report.configured:
        print(f"the six servos on {args.port} hold the RX150's configuration")
        return 0
    if report.ok:
        print(f"{len(report.differences)} item(s) differ that connect rewrites (as Interbotix "
              "does at every start): the chain can be connected")  # fmt: skip
        return 0
    print(f"{len(report.problems)} missing or wrong servo(s), {len(report.differences)} EEPROM "
          f"difference(s) ({kept} that connect refuses): rx150 hw restore {args.port} writes the "
          "RX150's configuration back" + ("; rx150 hw scan PORT --all-rates finds servos at "
                                         "other rates" if report.problems else ""))  # fmt: skip
    return 1


def _cmd_restore(args: argparse.Namespace) -> int:
    from rx150_env.hardware.restore import check_chain_config, restore_chain

    for line in restore_chain(args.port, torque_off=args.torque_off, latency_ms=args.latency_ms):
        print(line)
    report = check_chain_config(args.port, latency_ms=args.latency_ms)
    for line in report.problems:
        print(line)
    for d in report.differences:
        print(f"still: {d}")
    if report.configured:
        print(f"the six servos on {args.port} hold the RX150's configuration")
        return 0
    return 1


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
    from rx150_env.errors import check_number
    from rx150_env.hardware.chain_sim import SIM_LATENCY_MS, SimulatedChain

    if args.seconds is not None:
        check_number(args.seconds, "--seconds", 0.0, low_open=True, unit="s")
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
        "hw", help="the RX150's Dynamixel bus without ROS: scan, ping, read, check, restore, ..."
    )
    hw_sub = hw.add_subparsers(
        dest="hw_command", metavar="HW_COMMAND", required=True,
        help="scan, ping, read, check, restore, reboot or simulate",
    )  # fmt: skip

    def port_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("port", help=_PORT_HELP)
        p.add_argument("--baudrate", type=int, default=1_000_000, help="bps (default 1000000)")
        latency_arg(p)

    p = hw_sub.add_parser("scan", help="broadcast ping: every servo on the bus and its model")
    port_args(p)
    p.add_argument(
        "--all-rates", action="store_true", help="scan at every standard rate (9600-4500000 bps)"
    )
    p.set_defaults(hw_handler=_cmd_scan)
    p = hw_sub.add_parser(
        "check", help="compare the servos' IDs and EEPROM with the RX150's config (writes nothing)"
    )
    p.add_argument("port", help=_PORT_HELP)
    latency_arg(p)
    p.set_defaults(hw_handler=_cmd_check)
    p = hw_sub.add_parser(
        "restore", help="write the RX150's config back: rates, IDs, EEPROM (torque off only "
        "with --torque-off)",
    )  # fmt: skip
    p.add_argument("port", help=_PORT_HELP)
    p.add_argument(
        "--torque-off", action="store_true",
        help="switch off the torque of servos that hold it (support the arm first)",
    )  # fmt: skip
    latency_arg(p)
    p.set_defaults(hw_handler=_cmd_restore)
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
