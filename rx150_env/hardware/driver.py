"""``RX150Driver``: the real RX150 over its Dynamixel bus, through ``dynamixel_sdk``, without ROS.

What the Interbotix ``xs_sdk`` node does at start-up and while running, for one U2D2 port:

* **Start-up** (``connect``): open the port at 1 Mbps; ping every servo of the motor config and
  refuse a chain that is not an RX150's (a missing ID, or a model number other than the
  config's: three XM430-W350 = 1020, three XL430-W250 = 1060); torque off; write the motor
  config (Baud_Rate, Return_Delay_Time, Drive_Mode, Velocity_Limit, Min/Max_Position_Limit,
  Secondary_ID); the operating modes (the arm in position mode with the time-based profile,
  Drive Mode bit 2, Profile_Velocity 2000 ms, Profile_Acceleration 300 ms; the gripper in PWM
  mode); torque on.
* **Running**: ``read_state`` (one Sync Read of Present Current/Load, Velocity and Position,
  addresses 126-135, for all six servos), ``write_positions`` (one Sync Write of Goal Position),
  ``write_gripper_pwm``, ``set_profile``, ``torque``, ``reboot`` (after a hardware error),
  ``read_register`` / ``write_register`` by name.

Units are the project's: joint angles in radians in the robot's convention (the URDF's, MuJoCo's
qpos, the Interbotix API's; ``q = (ticks - 2048) * 2 pi / 4096`` once the drive modes are
written), velocities in rad/s, efforts in mA (XM430-W350) or percent of maximum torque
(XL430-W250, which has no current sensor), the gripper as its horn angle (rad) and PWM.

Safety:

* A goal outside the joint limits (``rx150.joint_limits``: the URDF's within the servos'
  position limits) or one whose profile would move a joint faster than ``velocity_limit`` is
  refused with a ``ConfigError`` naming the joint, the value and the range before any byte is
  sent; ``velocity_limit`` is also written to every servo's Velocity_Limit.
* **End of run** (``on_exit``, one of ``EXIT_POLICIES``): what ``close`` does, at the end of a
  ``with`` block (exception or not), on Ctrl-C, SIGTERM and SIGHUP (``with RX150Driver(...)``
  installs the handlers in the main thread) and when the interpreter exits: ``"hold"`` (the
  default, as Interbotix's ``xs_sdk``: torque stays on and the servos hold their last goal),
  ``"sleep"`` (the arm moves to the sleep pose at half ``velocity_limit`` at most, then torque
  off) or ``"torque-off"`` (torque off where the arm is: it falls).
* **Faults**: a servo that does not answer, whose replies stay corrupt after ``retries``
  retries, or whose status carries the Alert bit stops the arm (``halt``: with ``"hold"`` and
  ``"sleep"`` every answering arm servo holds where it is now, with ``"torque-off"`` the torque
  goes off; a servo that switched its own torque off for the fault, as an overload does, stays
  off, and one that rides through, as on a voltage error, keeps its torque) and raises
  ``rx150_env.errors.ServoError`` naming the servo, its joint and the Hardware Error Status
  bits (overload, overheating, input voltage, electrical shock, motor encoder) with their
  meaning. A port that fails (an unplugged adapter) raises ``ServoError`` of kind ``"port"``.
  A retry that succeeds is kept in ``warnings``.

Imports no simulator: the simulated chain (``chain_sim``) is only another port to open.
"""

from __future__ import annotations

import atexit
import contextlib
import logging
import math
import signal
import threading
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rx150_env.arm.kinematics import ARM_JOINT_NAMES, NUM_ARM_JOINTS
from rx150_env.errors import ConfigError, ServoError, check_choice, check_number
from rx150_env.hardware import bus_setup, eeprom, replies
from rx150_env.hardware import control_table as ct
from rx150_env.hardware.goal_check import (
    Cap,
    GoalCheck,
    check_velocity_limit,
    fits,
    velocity_profile,
)
from rx150_env.hardware.port_lock import PortLock
from rx150_env.hardware.protocol import (
    ALERT_BIT,
    BROADCAST_ID,
    MAX_ID,
    ErrorNumber,
    describe_hardware_error,
    hardware_error_names,
)
from rx150_env.hardware.rx150 import (
    ARM_MODE,
    GRIPPER_MODE,
    JOINT_NAMES,
    MOTOR_REGISTERS,
    MOTORS,
    SLEEP_POSITIONS,
    Motor,
    joint_limits,
)

__all__ = [
    "RX150Driver",
    "JointState",
    "ServoInfo",
    "scan",
    "open_port",
    "DEFAULT_BAUDRATE",
    "DEFAULT_LATENCY_MS",
    "check_servo_id",
    "scan_rates",
    "EXIT_POLICIES",
    "DEFAULT_ON_EXIT",
]

_log = logging.getLogger("rx150_env.hardware")
DEFAULT_BAUDRATE = 1_000_000
#: The USB-serial latency the SDK's packet timeouts assume (``dynamixel_sdk.port_handler.
#: LATENCY_TIMER``: a U2D2's FTDI chip at its default latency timer of 16 ms).
DEFAULT_LATENCY_MS = 16.0
_STATE_ADDRESS, _STATE_LENGTH = 126, 10  # Present Current/Load, Velocity, Position
_ERROR_NAMES = {e.value: e.name.replace("_", " ").lower() + " error" for e in ErrorNumber}
#: What the driver does to the arm at the end (``RX150Driver(on_exit=)``, ``--on-exit``).
EXIT_POLICIES = ("hold", "sleep", "torque-off")
#: Interbotix's: the servos keep their torque and hold (the arm never drops by surprise).
DEFAULT_ON_EXIT = "hold"
#: The signals ``with RX150Driver(...)`` ends on (SIGHUP: the terminal or SSH session closed).
_END_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _sdk() -> Any:
    try:
        import dynamixel_sdk
    except ImportError as exc:  # the optional extra
        raise ConfigError(
            "the hardware driver needs dynamixel-sdk: pip install 'rx150-env[hardware]'"
        ) from exc
    return dynamixel_sdk


def check_servo_id(servo_id: object, name: str = "servo ID") -> int:
    """A servo ID in [0, 252] (254 is the broadcast ID: it addresses every servo)."""
    return int(check_number(servo_id, name, 0, MAX_ID, integer=True))


def _packet_handler(sdk: Any) -> Any:
    """The SDK's Protocol 2.0 packet handler, keeping the data length of the last status packet.

    The SDK's reads slice the expected number of bytes out of a reply without checking its
    length field, so a reply cut short (with a valid CRC) passes its CRC bytes off as data;
    ``last_data_length`` (parameters after the error byte, -1 after a failed receive) lets the
    driver refuse it."""
    base = type(sdk.PacketHandler(2.0))

    class _Handler(base):  # type: ignore[misc, valid-type]
        last_data_length = -1

        def rxPacket(self, port: Any, *args: Any, **kwargs: Any) -> Any:  # noqa: N802
            rxpacket, result = super().rxPacket(port, *args, **kwargs)
            self.last_data_length = -1
            if result == sdk.COMM_SUCCESS and len(rxpacket) >= 7:
                self.last_data_length = (rxpacket[5] | rxpacket[6] << 8) - 4
            return rxpacket, result

    return _Handler()


@dataclass(frozen=True)
class JointState:
    """One sample of the six servos (``JOINT_NAMES`` order).

    Attributes:
        time: ``time.monotonic()`` when the reply arrived (s).
        position: rad (the gripper: its horn angle).
        velocity: rad/s.
        effort: mA on the XM430-W350 joints, percent of maximum torque on the XL430-W250 ones.
    """

    time: float
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


@dataclass(frozen=True)
class ServoInfo:
    """What ``rx150 hw read`` shows for one servo."""

    id: int
    joint: str | None
    model_number: int
    model: str
    firmware: int
    operating_mode: str
    torque: bool | None
    position: float
    temperature: int
    voltage: float
    hardware_error: tuple[str, ...]
    homing_offset: int = 0


def open_port(port: str, latency_ms: float = DEFAULT_LATENCY_MS) -> Any:
    """A ``dynamixel_sdk.PortHandler`` for ``port`` (not opened) whose packet timeouts assume
    ``latency_ms`` of latency instead of the SDK's fixed ``LATENCY_TIMER``.

    The SDK waits ``2 * LATENCY_TIMER + 2`` ms plus the transfer time for a reply (a broadcast
    ping: one ``LATENCY_TIMER`` plus 3 ms per ID). With ``latency_ms`` equal to the SDK's
    ``LATENCY_TIMER`` (the default) the timeouts are the SDK's own; a larger value suits a
    port with more latency (an adapter with a longer latency timer, a simulated chain
    (``rx150_env.hardware.chain_sim``) on a loaded machine, whose replies come from a thread).

    Raises:
        ConfigError: ``latency_ms`` outside [0, 10000] ms.
    """
    latency = float(check_number(latency_ms, "latency_ms", 0.0, 10_000.0, unit="ms"))
    sdk = _sdk()
    base = float(sdk.port_handler.LATENCY_TIMER)

    class _LatencyPortHandler(sdk.PortHandler):  # type: ignore[misc, name-defined]
        latency_ms = latency

        def setPacketTimeout(self, packet_length: int) -> None:  # noqa: N802 (the SDK's name)
            self.packet_start_time = self.getCurrentTime()
            self.packet_timeout = self.tx_time_per_byte * packet_length + 2.0 * latency + 2.0

        def setPacketTimeoutMillis(self, msec: float) -> None:  # noqa: N802
            # Only broadcastPing sets one: its formula holds one LATENCY_TIMER.
            super().setPacketTimeoutMillis(msec + latency - base)

        # An adapter unplugged (or a port that vanished) fails every read and write with an
        # OSError (pyserial's SerialException, termios.error): a ServoError of kind "port".
        def readPort(self, length: int) -> Any:  # noqa: N802
            with _port_lost(self.port_name):
                return super().readPort(length)

        def writePort(self, packet: Any) -> Any:  # noqa: N802
            with _port_lost(self.port_name):
                return super().writePort(packet)

        def clearPort(self) -> None:  # noqa: N802
            with _port_lost(self.port_name):
                super().clearPort()

    return _LatencyPortHandler(str(port))


@contextlib.contextmanager
def _port_lost(port_name: str) -> Any:
    import termios

    try:
        yield
    except (OSError, termios.error) as exc:
        raise ServoError(
            f"port {port_name} failed ({exc}): the adapter was unplugged or lost power, or the "
            "port vanished; nothing can reach the servos (they do what their last goal says)",
            0, None, "port",
        ) from exc  # fmt: skip


def scan(
    port: str, baudrate: int = DEFAULT_BAUDRATE, *, latency_ms: float = DEFAULT_LATENCY_MS
) -> dict[int, tuple[int, int]]:
    """Broadcast ping: every servo on the bus, ``id -> (model number, firmware)``."""
    drv = RX150Driver(port, baudrate, latency_ms=latency_ms, read_only=True)
    drv.open()
    try:
        return drv.scan()
    finally:
        drv.close(torque_off=False)


def scan_rates(
    port: str, rates: Iterable[int] | None = None, *, latency_ms: float = DEFAULT_LATENCY_MS
) -> dict[int, dict[int, tuple[int, int]]]:
    """Broadcast ping at every standard rate (or ``rates``): ``bps -> {id: (model, firmware)}``
    for each rate where a servo answered. Read-only; one port lock for all rates."""
    drv = RX150Driver(port, DEFAULT_BAUDRATE, latency_ms=latency_ms, read_only=True)
    drv.open()
    found = {}
    try:
        for bps in sorted(ct.BAUD_RATES.values() if rates is None else rates, reverse=True):
            try:
                drv.set_port_baudrate(bps)
            except ConfigError:  # a rate this port cannot run (a pty at 4.5 Mbps)
                continue
            servos = drv.scan()
            if servos:
                found[bps] = servos
    finally:
        drv.close(torque_off=False)
    return found


class RX150Driver:
    """The RX150's six servos on one port.

    Args:
        port: Serial port of the U2D2 (``/dev/ttyUSB0``, ``/dev/ttyDXL``, a simulated chain's
            ``/dev/pts/N``).
        baudrate: Bus speed (bps); the motor config's is 1 Mbps.
        velocity_limit: Fastest joint speed a goal may ask for (rad/s): the driver's own limit
            (``goal_check.GoalCheck``), kept apart from the servos' EEPROM Velocity_Limit,
            which stays the motor config's 131 units (pi rad/s). Default pi rad/s.
        retries: Retries of a read whose reply timed out or was corrupt before the arm stops.
        motors: The motor config (``rx150.MOTORS``).
        latency_ms: The port's latency (ms) the reply timeouts allow for (``open_port``): the
            SDK's 16 ms (a U2D2 at its FTDI default) by default, which is what real hardware
            needs; a simulated chain on a loaded machine needs more
            (``chain_sim.SIM_LATENCY_MS``), or a busy CPU reads as a silent servo.
        read_only: Diagnostics (``rx150 hw scan / ping / read / check``): every write is
            refused, ``stop`` sends nothing, so a fault never switches the torque off.
        lock: Take the port's exclusive lock (``port_lock.PortLock``) when opening.
        on_exit: What ``close`` (and a fault, a signal) does to the arm: one of
            ``EXIT_POLICIES`` (module docstring); default ``DEFAULT_ON_EXIT`` (hold).
    """

    def __init__(
        self,
        port: str,
        baudrate: int = DEFAULT_BAUDRATE,
        *,
        velocity_limit: float = math.pi,
        retries: int = 1,
        motors: Sequence[Motor] = MOTORS,
        latency_ms: float = DEFAULT_LATENCY_MS,
        read_only: bool = False,
        lock: bool = True,
        on_exit: str = DEFAULT_ON_EXIT,
    ) -> None:
        self.on_exit = check_choice(on_exit, "on_exit", EXIT_POLICIES)
        if baudrate not in ct.BAUD_RATES.values():
            raise ConfigError(
                f"baudrate must be one of {sorted(ct.BAUD_RATES.values())}; got {baudrate!r}"
            )
        self.limits = joint_limits()
        self.goal_check = GoalCheck(ARM_JOINT_NAMES, self.limits, velocity_limit)
        self.retries = int(check_number(retries, "retries", 0, 10, integer=True))
        self.latency_ms = float(check_number(latency_ms, "latency_ms", 0.0, 10_000.0, unit="ms"))
        self.port_name = str(port)
        self.baudrate = int(baudrate)
        self.motors = tuple(motors)
        self.ids = tuple(m.id for m in self.motors)
        self.warnings: list[str] = []
        self.lock = threading.RLock()
        self.moving_time = np.full(5, ARM_MODE.profile_velocity / 1000.0)
        self.accel_time = np.full(5, ARM_MODE.profile_acceleration / 1000.0)
        self.last_state: JointState | None = None
        self._sdk = _sdk()
        self._port: Any = None
        self._ph = _packet_handler(self._sdk)
        self._old_handlers: dict[int, Any] = {}
        self._torque_on = False
        self.read_only = bool(read_only)
        self.port_lock = PortLock(self.port_name) if lock else None
        #: Homing_Offset (ticks) of each servo, as read at connect: positions include it.
        self.homing_offsets = np.zeros(len(self.motors), dtype=np.int64)
        #: Per arm joint: True while it runs the time-based profile (Drive Mode bit 2).
        self.time_profile = np.ones(5, dtype=bool)
        self.sysfs = bus_setup.SYSFS_USB_SERIAL
        self.last_bad_reply: str | None = None
        #: The last position goal sent to each arm joint (NaN: none yet), from which a
        #: trajectory point's speed is checked.
        self.last_goals = np.full(5, np.nan)

    @property
    def velocity_limit(self) -> float:
        """The driver's speed limit (rad/s) for position goals; not the servos' EEPROM."""
        return self.goal_check.velocity_limit

    @velocity_limit.setter
    def velocity_limit(self, value: float) -> None:
        self.goal_check.velocity_limit = check_velocity_limit(value)
        #: What the end of the run did to the arm (``close``), for the run's report.
        self.end_report: str | None = None

    # ----- life cycle --------------------------------------------------------------------
    def open(self) -> None:
        """Open the port at ``baudrate`` (nothing is written to the servos)."""
        if self._port is not None:
            return
        if self.port_lock is not None:
            self.port_lock.acquire()  # one process per port: refused before any byte is sent
        port = open_port(self.port_name, self.latency_ms)
        try:
            ok = port.openPort()
        except Exception as exc:  # pyserial: no such file, permission denied
            self._release_lock()
            raise ConfigError(f"port {self.port_name!r} cannot be opened: {exc}") from exc
        if not ok or not port.setBaudRate(self.baudrate):
            port.closePort()
            self._release_lock()
            raise ConfigError(f"port {self.port_name!r} cannot be opened at {self.baudrate} bps")
        self._port = port
        self._sync_read = self._sdk.GroupSyncRead(port, self._ph, _STATE_ADDRESS, _STATE_LENGTH)
        for i in self.ids:
            self._sync_read.addParam(i)
        self._sync_write = self._sdk.GroupSyncWrite(port, self._ph, 116, 4)
        atexit.register(self._atexit)

    def _release_lock(self) -> None:
        if self.port_lock is not None:
            self.port_lock.release()

    def connect(self) -> RX150Driver:
        """Open, check that the chain is an RX150's (IDs, models, firmware, the EEPROM items the
        motor config does not write), write the motor config and modes, torque on."""
        self.open()
        try:  # nothing is written before configure: a refused chain is left as it was
            found = self.check_chain()
            self.check_bus_setup(found)
            self.check_eeprom(refuse=True)
        except BaseException:
            self.close(torque_off=False)
            raise
        self.configure()
        return self

    def check_bus_setup(self, found: Mapping[int, tuple[int, int]]) -> None:
        """Refuse servos whose firmware predates the time-based profile; warn about a USB
        adapter whose latency timer starves the 100 Hz loop (``bus_setup``)."""
        old = bus_setup.firmware_problems(
            {sid: (self.joint_of(sid) or "?", fw) for sid, (_, fw) in found.items()}
        )
        if old:
            raise ConfigError(
                f"{'; '.join(old)} (Drive Mode bit 2, which the RX150's arm runs): update the "
                "firmware with ROBOTIS DYNAMIXEL Wizard 2.0 (Tools > Firmware Update)"
            )
        problem = bus_setup.latency_problem(self.port_name, self.sysfs)
        if problem:
            self._warn(problem)

    def read_eeprom(self, servo_id: int, model_number: int) -> dict[str, int]:
        """A servo's EEPROM items (addresses 7-63, one read; ``eeprom.parse``)."""
        f = ct.Field("EEPROM", eeprom.EEPROM_START, eeprom.EEPROM_LENGTH, False, 0)
        with self.lock:
            port = self._need_port()
            result = self._sdk.COMM_TX_FAIL
            for _ in range(self.retries + 1):
                data, result, error = self._ph.readTxRx(port, servo_id, f.address, f.size)
                if result == self._sdk.COMM_SUCCESS:
                    why = replies.bad_length(self._received(data), f.size)
                    if why is None:
                        self._status(servo_id, error, "a read of its EEPROM")
                        return eeprom.parse(model_number, bytes(data))
                    result = self._sdk.COMM_RX_CORRUPT
            raise self._fail(servo_id, result, "a read of its EEPROM")

    def check_eeprom(self, refuse: bool = False) -> list[eeprom.Difference]:
        """Every EEPROM item of the six servos that differs from the RX150's configuration
        (``eeprom``); keeps each servo's Homing_Offset, which positions then include.

        Raises:
            ConfigError: with ``refuse``, an item that ``connect`` does not rewrite differs
                (Homing_Offset, the current / PWM / temperature / voltage limits, Shutdown);
                the message lists them and names ``rx150 hw restore``.
        """
        diffs = []
        for k, m in enumerate(self.motors):
            values = self.read_eeprom(m.id, m.model_number)
            self.homing_offsets[k] = values.get("Homing_Offset", 0)
            diffs += eeprom.compare(m, values)
        kept = [d for d in diffs if d.kept]
        if refuse and kept:
            raise ConfigError(
                f"the servos on {self.port_name} hold EEPROM settings the RX150 does not run "
                f"with (a script wrote them; they stay after a power cycle): "
                f"{'; '.join(map(str, kept))}. Nothing was moved: `rx150 hw check "
                f"{self.port_name}` lists them, `rx150 hw restore {self.port_name}` writes "
                "the RX150's values back"
            )
        return diffs

    def close(self, torque_off: bool | None = None) -> None:
        """Apply the end-of-run policy ``on_exit`` (best effort) and close the port.

        Args:
            torque_off: None: the policy; True: torque off whatever the policy; False:
                leave the servos as they are (diagnostics that never moved the arm).
        """
        with self.lock:
            if self._port is None:
                return
            if torque_off is None:
                self.end_report = self._end(self.on_exit)
            elif torque_off:
                self.stop()
                self.end_report = "torque off on every servo"
            with contextlib.suppress(Exception):  # a lost port cannot be closed cleanly
                self._port.closePort()
            self._port = None
            self._release_lock()
        atexit.unregister(self._atexit)

    def _end(self, policy: str) -> str:
        """Do what ``policy`` says to the arm; say what was done."""
        if policy == "torque-off":
            self.stop()
            return "torque-off: torque off on every servo"
        if policy == "sleep":
            try:
                self._go_to_sleep()
            except Exception as exc:  # a servo or the port failed: the arm cannot get there
                self.stop()
                return f"sleep: the move to the sleep pose failed ({exc}); torque off"
            self.stop()
            return "sleep: moved to the sleep pose, then torque off on every servo"
        return "hold: " + self._hold_report()

    def _hold_report(self) -> str:
        off = []
        for m in self.motors:
            with contextlib.suppress(Exception):
                value, result, _ = self._ph.read1ByteTxRx(self._port, m.id, 64)
                if result == self._sdk.COMM_SUCCESS and not value:
                    off.append(m.name)
        if not off:
            return "torque on, every servo holds its goal"
        return f"torque on, the servos hold their goals; torque off on {', '.join(off)}"

    def _go_to_sleep(self) -> None:
        """The arm joints to the sleep pose at half ``velocity_limit`` at most; wait there."""
        state = self.read_state()
        goals = dict(zip(ARM_JOINT_NAMES, SLEEP_POSITIONS[:NUM_ARM_JOINTS], strict=True))
        far = max(
            abs(q - state.position[i]) for i, q in enumerate(SLEEP_POSITIONS[:NUM_ARM_JOINTS])
        )
        moving = max(2.0, 3.0 * far / self.velocity_limit)  # 4/3 of the ramp-free speed
        with contextlib.suppress(ServoError):  # a gripper at fault keeps what it has
            self.write_gripper_pwm(0)
        self.set_profile(moving, moving / 4)
        self.write_positions(goals)
        deadline = time.monotonic() + moving + 1.0
        while time.monotonic() < deadline:
            time.sleep(0.05)
            q = self.read_state().position
            if max(abs(q[i] - g) for i, g in enumerate(SLEEP_POSITIONS[:NUM_ARM_JOINTS])) < 0.05:
                return

    def halt(self) -> str:
        """Stop the arm now (a fault, a signal, a time limit), under ``on_exit``: with
        ``"hold"`` and ``"sleep"`` every arm servo that answers holds where it is (its goal
        becomes its present position, a move in progress stops), with ``"torque-off"`` the
        torque goes off. Errors are ignored (a servo at fault is what stopped the run); a
        servo whose own shutdown switched its torque off stays off. Returns what was done."""
        with self.lock:
            if self._port is None:
                return "the port is closed"
            if self.read_only:  # diagnostics never move the arm
                return "nothing sent (a read-only session)"
            if self.on_exit == "torque-off":
                self.stop()
                return "torque off on every servo"
            self._port.is_using = False  # a transaction cut short by an exception keeps it set
            held = []
            for m in self.motors[:NUM_ARM_JOINTS]:
                with contextlib.suppress(Exception):
                    value, result, _ = self._ph.read4ByteTxRx(self._port, m.id, 132)
                    if result != self._sdk.COMM_SUCCESS:
                        continue
                    value = value - (1 << 32) if value >= 1 << 31 else value
                    result, _ = self._ph.write4ByteTxRx(self._port, m.id, 116, value & 0xFFFFFFFF)
                    if result == self._sdk.COMM_SUCCESS:
                        held.append(m.name)
            return f"held where it was: {', '.join(held) or 'no servo answered'}"

    def _atexit(self) -> None:
        with contextlib.suppress(Exception):
            self.close()

    def __enter__(self) -> RX150Driver:
        if threading.current_thread() is threading.main_thread():
            for sig in _END_SIGNALS:
                if signal.getsignal(sig) is not signal.SIG_IGN:  # nohup's SIGHUP stays ignored
                    self._old_handlers[sig] = signal.signal(sig, self._on_signal)
        try:
            return self.connect()
        except BaseException:
            self.__exit__()
            raise

    def __exit__(self, *exc: object) -> None:
        try:
            self.close()
        finally:
            for sig, old in self._old_handlers.items():
                signal.signal(sig, old)
            self._old_handlers.clear()

    def _on_signal(self, signum: int, frame: Any) -> None:
        self.halt()  # stop the arm first, then let Python unwind (``close``: the policy)
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise SystemExit(128 + signum)

    @property
    def packet_timeout(self) -> float:
        """How long (s) a reply to a short instruction is waited for before a try fails."""
        return (2.0 * self.latency_ms + 2.0) / 1000.0

    # ----- names -------------------------------------------------------------------------
    def joint_of(self, servo_id: int) -> str | None:
        """The joint of servo ``servo_id`` (None if the config has no such ID)."""
        return next((m.name for m in self.motors if m.id == servo_id), None)

    def motor(self, joint: str) -> Motor:
        """The motor config entry of ``joint``."""
        for m in self.motors:
            if m.name == joint:
                return m
        raise ConfigError(
            f"joint must be one of {tuple(m.name for m in self.motors)}; got {joint!r}"
        )

    def _who(self, servo_id: int) -> str:
        joint = self.joint_of(servo_id)
        return f"servo {servo_id}" + (f" ({joint})" if joint else "")

    # ----- low level ---------------------------------------------------------------------
    def _need_port(self) -> Any:
        if self._port is None:
            raise ConfigError(f"port {self.port_name!r} is not open (call open() or connect())")
        return self._port

    def _fail(self, servo_id: int, result: int, what: str) -> ServoError:
        kind = "silent" if result == self._sdk.COMM_RX_TIMEOUT else "corrupt"
        bad, self.last_bad_reply = self.last_bad_reply, None
        why = (
            "did not answer"
            if kind == "silent"
            else f"answered with a corrupt reply ({self._ph.getTxRxResult(result)}"
            + (f"; {bad.split(': ', 1)[-1]}" if bad else "")
            + ")"
        )
        done = self.halt()
        return ServoError(
            f"{self._who(servo_id)} {why} to {what} after {self.retries + 1} tries; the arm "
            f"stopped ({done}). Check its cable and power (port {self.port_name})",
            servo_id, self.joint_of(servo_id), kind,
        )  # fmt: skip

    def _status(self, servo_id: int, error: int, what: str) -> None:
        """Raise for a status packet's error byte (Alert: stop the arm and name the bits)."""
        if error & ALERT_BIT:
            bits = self._hardware_error_bits(servo_id)
            names = tuple(hardware_error_names(bits))
            done = self.halt()
            raise ServoError(
                f"{self._who(servo_id)} reports a hardware error: "
                f"{', '.join(names) or 'alert bit without Hardware Error Status bits'} "
                f"(Hardware Error Status 0x{bits:02X}: {describe_hardware_error(bits)}); the "
                f"arm stopped ({done}). Remove the cause, then reboot the servo "
                f"(RX150Driver.reboot, rx150 hw reboot)",
                servo_id, self.joint_of(servo_id), "hardware", bits, names,
            )  # fmt: skip
        if error & 0x7F:
            number = error & 0x7F
            name = _ERROR_NAMES.get(number, f"error {number}")
            raise ServoError(
                f"{self._who(servo_id)} refused {what}: {name}",
                servo_id, self.joint_of(servo_id), "refused", number, (name,),
            )  # fmt: skip

    def _hardware_error_bits(self, servo_id: int) -> int:
        for _ in range(self.retries + 1):
            value, result, _ = self._ph.read1ByteTxRx(self._port, servo_id, 70)
            if result == self._sdk.COMM_SUCCESS:
                return int(value)
        return 0

    def read_register(self, joint: str, name: str) -> int:
        """One register of one joint's servo, by name (``"Present_Temperature"``)."""
        m = self.motor(joint)
        return self._read_id(m.id, m.model_number, name)

    def _read_id(self, servo_id: int, model_number: int, name: str) -> int:
        f = self._field(model_number, name)
        with self.lock:
            port = self._need_port()
            for attempt in range(self.retries + 1):
                data, result, error = self._ph.readTxRx(port, servo_id, f.address, f.size)
                if result == self._sdk.COMM_SUCCESS:
                    value, why = self._decode(f, data)
                    if why is not None:  # a short or impossible reply is a bus error
                        result = self._bad_reply(servo_id, why)
                        continue
                    self._status(servo_id, error, f"a read of {name}")
                    if attempt:
                        self._warn(
                            f"{self._who(servo_id)}: read of {name} needed {attempt + 1} tries"
                        )
                    return value
            raise self._fail(servo_id, result, f"a read of {name}")

    def _decode(self, f: ct.Field, data: list[int]) -> tuple[int, str | None]:
        why = replies.bad_length(self._received(data), f.size)
        if why is not None:
            return 0, why
        value = int.from_bytes(bytes(data), "little", signed=f.signed)
        return value, replies.bad_value(f, value)

    def _received(self, data: list[int]) -> int:
        """How many data bytes the last status packet carried (its length field)."""
        n = getattr(self._ph, "last_data_length", -1)
        return n if n >= 0 else len(data)

    def _bad_reply(self, servo_id: int, why: str) -> int:
        self.last_bad_reply = f"{self._who(servo_id)}: {why}"
        return int(self._sdk.COMM_RX_CORRUPT)

    def read_id(self, servo_id: int, model_number: int, name: str) -> int:
        """One register of any servo on the bus, by ID and model (``rx150 hw restore``)."""
        return self._read_id(check_servo_id(servo_id), model_number, name)

    def write_id(self, servo_id: int, model_number: int, name: str, value: int) -> None:
        """Write one register of any servo by ID and model, unchecked but for the register's
        range (``rx150 hw restore``, which sets IDs and rates; scripts use
        ``write_register``)."""
        self._write_id(check_servo_id(servo_id), model_number, name, value)

    def change_id(self, servo_id: int, model_number: int, new_id: int) -> None:
        """Renumber a servo (torque off): the write is not waited for (a servo may answer it
        from either ID), then the new ID must answer a ping."""
        old, new = check_servo_id(servo_id), check_servo_id(new_id, "new servo ID")
        if self.read_only:
            raise ConfigError("a write of ID: this is a read-only session")
        with self.lock:
            port = self._need_port()
            self._ph.write1ByteTxOnly(port, old, ct.table(model_number)["ID"].address, new)
            time.sleep(0.01)
            with contextlib.suppress(Exception):
                port.clearPort()
            self.ping(new)

    def write_register(self, joint: str, name: str, value: int) -> None:
        """Write one register of one joint's servo by name; the servo's answer is checked.

        The write passes the goal check (``goal_check.GoalCheck.register``): the register's
        range, no ID or Baud_Rate change, PWM / current / velocity goals within their limits,
        a position goal within the joint limits and the velocity limit, and a velocity-based
        Profile_Velocity capped at the velocity limit (and said so).
        """
        m = self.motor(joint)
        f = self._field(m.model_number, name)
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ConfigError(f"value of register {name} must be an integer; got {value!r}")
        value = self.goal_check.register(name, f, int(value))
        i = JOINT_NAMES.index(m.name)
        if name == "Goal_Position" and i < 5:
            q = ct.ticks_to_rad(value - int(self.homing_offsets[i]))
            self.write_positions({m.name: q})
            return
        if name == "Goal_Position":  # the gripper in position mode: its position limits
            if not m.min_position <= value <= m.max_position:
                raise ConfigError(
                    f"value of register Goal_Position of joint {m.name} must be in "
                    f"[{m.min_position}, {m.max_position}]; got {value} (refused: nothing was sent)"
                )
        if name == "Profile_Velocity" and i < 5 and not self.time_profile[i]:
            value, note = velocity_profile(self.goal_check, m.name, value)
            if note:
                self._warn(note)
        self._write_id(m.id, m.model_number, name, value)

    def _write_id(self, servo_id: int, model_number: int, name: str, value: int) -> None:
        f = self._field(model_number, name)
        if not f.writable:
            raise ConfigError(f"register {name} is read-only")
        if self.read_only:
            raise ConfigError(
                f"a write of {name} to {self._who(servo_id)}: this is a read-only session "
                "(diagnostics write nothing)"
            )
        fits(f, int(value))
        data = list(int(value).to_bytes(f.size, "little", signed=value < 0))
        with self.lock:
            port = self._need_port()
            for attempt in range(self.retries + 1):
                result, error = self._ph.writeTxRx(port, servo_id, f.address, f.size, data)
                if result == self._sdk.COMM_SUCCESS:
                    self._status(servo_id, error, f"a write of {name} = {value}")
                    if attempt:
                        self._warn(
                            f"{self._who(servo_id)}: write of {name} needed {attempt + 1} tries"
                        )
                    return
            raise self._fail(servo_id, result, f"a write of {name} = {value}")

    @staticmethod
    def _field(model_number: int, name: str) -> ct.Field:
        fields = ct.table(model_number)
        if name not in fields:
            raise ConfigError(
                f"register must be one of the {ct.MODEL_NAMES[model_number]}'s {sorted(fields)}; "
                f"got {name!r}"
            )
        return fields[name]

    def _warn(self, msg: str) -> None:
        self.warnings.append(msg)
        _log.warning("%s", msg)

    # ----- the chain ---------------------------------------------------------------------
    def scan(self) -> dict[int, tuple[int, int]]:
        """Broadcast ping: ``id -> (model number, firmware)`` of every servo that answers."""
        with self.lock:
            found, result = self._ph.broadcastPing(self._need_port())
        if result not in (self._sdk.COMM_SUCCESS, self._sdk.COMM_RX_TIMEOUT):
            _log.warning("broadcast ping: %s", self._ph.getTxRxResult(result))
        return {int(i): (int(v[0]), int(v[1])) for i, v in sorted(found.items())}

    def ping(self, servo_id: int) -> tuple[int, int]:
        """``(model number, firmware)`` of one servo (``ServoError`` if it does not answer)."""
        with self.lock:
            port = self._need_port()
            for _ in range(self.retries + 1):
                model, result, error = self._ph.ping(port, servo_id)
                if result == self._sdk.COMM_SUCCESS:
                    fw, _, _ = self._ph.read1ByteTxRx(port, servo_id, 6)
                    return int(model), int(fw)
            raise ServoError(
                f"{self._who(servo_id)} did not answer a ping on {self.port_name} at "
                f"{self.baudrate} bps",
                servo_id, self.joint_of(servo_id), "silent",
            )  # fmt: skip

    def check_chain(self) -> dict[int, tuple[int, int]]:
        """Ping every servo of the config; refuse a chain that is not an RX150's.

        Raises:
            ConfigError: a servo is missing or has another model; the message lists what
                answered and what the RX150 needs.
        """
        found: dict[int, tuple[int, int]] = {}
        problems = []
        for m in self.motors:
            try:
                found[m.id] = self.ping(m.id)
            except ServoError:
                problems.append(f"ID {m.id} ({m.name}) does not answer")
                continue
            if found[m.id][0] != m.model_number:
                got = ct.MODEL_NAMES.get(found[m.id][0], "unknown")
                problems.append(
                    f"ID {m.id} ({m.name}) is model {found[m.id][0]} ({got}), not "
                    f"{m.model_number} ({ct.MODEL_NAMES[m.model_number]})"
                )
        if problems:
            need = ", ".join(f"{m.id}={ct.MODEL_NAMES[m.model_number]}" for m in self.motors)
            raise ConfigError(
                f"the servos on {self.port_name} are not an RX150's: {'; '.join(problems)}. "
                f"An RX150 has IDs {need} at {self.baudrate} bps (rx150 hw scan lists the bus)"
            )
        return found

    def configure(self) -> None:
        """Write the motor config and operating modes the Interbotix driver writes; torque on."""
        with self.lock:
            self.torque(False)
            for m in self.motors:
                for reg, attr in MOTOR_REGISTERS:
                    value = getattr(m, attr)
                    if reg == "Baud_Rate":
                        continue  # all servos or none, last (set_bus_baudrate)
                    if reg == "Drive_Mode" and m.name != "gripper":
                        value |= ct.DRIVE_TIME_PROFILE  # the arm's profile_type: time
                    self._write_id(m.id, m.model_number, reg, value)
            self.time_profile[:] = True
            self._write_modes(self.motors)
            rates = {m.baud_rate for m in self.motors}
            if len(rates) == 1 and ct.BAUD_RATES[next(iter(rates))] != self.baudrate:
                self.set_bus_baudrate(ct.BAUD_RATES[next(iter(rates))])
            self.torque(True)

    def set_port_baudrate(self, bps: int) -> None:
        """Switch the port (not the servos) to ``bps``."""
        if bps not in ct.BAUD_RATES.values():
            raise ConfigError(
                f"baudrate must be one of {sorted(ct.BAUD_RATES.values())}; got {bps!r}"
            )
        with self.lock:
            if not self._need_port().setBaudRate(bps):
                raise ConfigError(f"port {self.port_name!r} cannot run at {bps} bps")
            self.baudrate = int(bps)

    def set_bus_baudrate(self, bps: int, ids: Sequence[int] | None = None) -> None:
        """Move every servo (of ``ids``, default the config's) to ``bps``, then the port: all
        or none. Each servo answers at the old rate and then changes; if one refuses or does
        not answer, it and the ones already moved are moved back and ``ServoError`` names it;
        if one is missing at the new rate, all go back."""
        code = next((c for c, r in ct.BAUD_RATES.items() if r == bps), None)
        if code is None:
            raise ConfigError(
                f"baudrate must be one of {sorted(ct.BAUD_RATES.values())}; got {bps!r}"
            )
        old = self.baudrate
        targets = [m for m in self.motors if ids is None or m.id in ids]
        with self.lock:
            moved: list[Motor] = []
            try:
                for m in targets:
                    self._write_id(m.id, m.model_number, "Baud_Rate", code)
                    moved.append(m)
                self.set_port_baudrate(bps)
                for m in targets:
                    self.ping(m.id)
            except (ServoError, ConfigError):
                # Every servo written to may have moved (a lost answer is not a refusal); at
                # the new rate only the moved ones hear their rate set back.
                self._move_back(targets[: len(moved) + 1], bps, old)
                raise
        self._warn(f"the servos on {self.port_name} moved from {old} to {bps} bps (all of them)")

    def _move_back(self, moved: Sequence[Motor], new: int, old: int) -> None:
        code = next(c for c, r in ct.BAUD_RATES.items() if r == old)
        with contextlib.suppress(Exception):
            self.set_port_baudrate(new)
        for m in moved:
            with contextlib.suppress(Exception):
                self._write_id(m.id, m.model_number, "Baud_Rate", code)
        with contextlib.suppress(Exception):
            self.set_port_baudrate(old)

    def _write_modes(self, motors: Iterable[Motor]) -> None:
        for m in motors:
            mode = GRIPPER_MODE if m.name == "gripper" else ARM_MODE
            self._write_id(
                m.id, m.model_number, "Operating_Mode", ct.MODE_CODES[mode.operating_mode]
            )
            if m.name != "gripper":
                i = JOINT_NAMES.index(m.name)
                self._write_id(
                    m.id, m.model_number, "Profile_Velocity", round(self.moving_time[i] * 1000)
                )
                self._write_id(m.id, m.model_number, "Profile_Acceleration",
                               round(self.accel_time[i] * 1000))  # fmt: skip

    def torque(self, on: bool, joints: Iterable[str] | None = None) -> None:
        """Torque on or off (all servos, or the named joints)."""
        with self.lock:
            for m in self.motors if joints is None else [self.motor(j) for j in joints]:
                self._write_id(m.id, m.model_number, "Torque_Enable", int(bool(on)))
            if joints is None:
                self._torque_on = bool(on)

    def stop(self) -> None:
        """Torque off on every servo at once (one broadcast write; no answers, errors ignored).
        A read-only session sends nothing."""
        with self.lock:
            if self._port is None or self.read_only:
                return
            with contextlib.suppress(Exception):
                self._port.is_using = False  # a read cut short by an exception keeps it set
                self._ph.write1ByteTxOnly(self._port, BROADCAST_ID, 64, 0)
            # Then once more to each servo, waiting for its answer: the broadcast has been
            # processed when this returns, and a garbled broadcast is made good (a servo that
            # does not answer costs one packet timeout).
            for i in self.ids:
                with contextlib.suppress(Exception):
                    self._ph.write1ByteTxRx(self._port, i, 64, 0)
            self._torque_on = False

    def reboot(self, joints: Iterable[str], torque: bool = True, timeout: float = 2.0) -> None:
        """Reboot servos (clears a hardware error), wait until they answer, rewrite their
        modes and profile (RAM is reset by a reboot), then torque on if ``torque``."""
        motors = [self.motor(j) for j in joints]
        with self.lock:
            port = self._need_port()
            for m in motors:
                self._ph.reboot(port, m.id)
            deadline = time.monotonic() + timeout
            for m in motors:
                while True:
                    _, result, _ = self._ph.ping(port, m.id)
                    if result == self._sdk.COMM_SUCCESS:
                        break
                    if time.monotonic() > deadline:
                        raise self._fail(m.id, result, "a ping after its reboot")
                    time.sleep(0.01)
            self._write_modes(motors)
            if torque:
                self.torque(True, [m.name for m in motors])

    # ----- state and goals ---------------------------------------------------------------
    def read_state(self) -> JointState:
        """Position, velocity and effort of the six servos (one Sync Read).

        A servo that does not answer or keeps answering corrupt replies, or one with the Alert
        bit, stops the arm and raises ``ServoError``.
        """
        with self.lock:
            port = self._need_port()
            rows = self._sync_read_rows(port)
            if rows is None:  # find who failed: read each servo on its own
                rows = {}
                for m in self.motors:
                    rows[m.id] = self._read_one(port, m.id)
                self._warn("sync read failed once; each servo answered on its own")
            pos, vel, eff = np.zeros(6), np.zeros(6), np.zeros(6)
            for k, m in enumerate(self.motors):
                data, error = rows[m.id]
                self._status(m.id, error, "a sync read")
                load, v, ticks = self._state_values(m, data)
                eff[k] = load * (ct.CURRENT_UNIT if m.model_number == 1020 else ct.LOAD_UNIT)
                vel[k] = v * ct.VELOCITY_UNIT
                pos[k] = ct.ticks_to_rad(ticks - int(self.homing_offsets[k]))
            self.last_state = JointState(time.monotonic(), pos, vel, eff)
            return self.last_state

    def _state_fields(self, m: Motor) -> tuple[ct.Field, ct.Field, ct.Field]:
        fields = ct.table(m.model_number)
        load = fields["Present_Current" if m.model_number == 1020 else "Present_Load"]
        return load, fields["Present_Velocity"], fields["Present_Position"]

    def _state_values(self, m: Motor, data: list[int]) -> tuple[int, int, int]:
        raw = bytes(data)
        out = []
        for f in self._state_fields(m):
            lo = f.address - _STATE_ADDRESS
            out.append(int.from_bytes(raw[lo : lo + f.size], "little", signed=f.signed))
        return out[0], out[1], out[2]

    def _bad_state(self, servo_id: int, data: list[int]) -> str | None:
        """Why a state reply cannot be right: its length, or a value out of physical range."""
        why = replies.bad_length(self._received(data), _STATE_LENGTH)
        if why is not None:
            return why
        m = next(m for m in self.motors if m.id == servo_id)
        for f, value in zip(self._state_fields(m), self._state_values(m, data), strict=True):
            why = replies.bad_value(f, value)
            if why is not None:
                return why
        return None

    def _sync_read_rows(self, port: Any) -> dict[int, tuple[list[int], int]] | None:
        failed = None
        for attempt in range(self.retries + 1):
            rows = {}
            if self._sync_read.txPacket() != self._sdk.COMM_SUCCESS:
                continue
            for i in self.ids:
                data, result, error = self._ph.readRx(port, i, _STATE_LENGTH)
                if result == self._sdk.COMM_SUCCESS and self._bad_state(i, data):
                    failed = f"{self._who(i)}: {self._bad_state(i, data)}"
                    break
                if result != self._sdk.COMM_SUCCESS:
                    failed = f"{self._who(i)}: {self._ph.getTxRxResult(result)}"
                    break
                rows[i] = (data, error)
            else:
                if attempt:
                    self._warn(f"sync read needed {attempt + 1} tries (first: {failed})")
                return rows
        return None

    def _read_one(self, port: Any, servo_id: int) -> tuple[list[int], int]:
        result = self._sdk.COMM_TX_FAIL
        for _ in range(self.retries + 1):
            data, result, error = self._ph.readTxRx(port, servo_id, _STATE_ADDRESS, _STATE_LENGTH)
            if result == self._sdk.COMM_SUCCESS:
                why = self._bad_state(servo_id, data)
                if why is None:
                    return data, error
                result = self._bad_reply(servo_id, why)
        raise self._fail(servo_id, result, "a read of its state")

    def check_goals(
        self, goals: Mapping[str, float], caps: list[Cap] | None = None
    ) -> dict[str, float]:
        """Refuse goals outside the joint limits or faster than ``velocity_limit`` from the
        present position (nothing is sent; ``goal_check.GoalCheck``); return them as floats.
        A joint with no profile (moving_time 0) gets one within the limit: its ``Cap`` goes to
        ``caps``, for the caller to write before the goal."""
        out = {joint: self.goal_check.position(joint, value) for joint, value in goals.items()}
        state = self.last_state
        if state is None or time.monotonic() - state.time > 0.2:
            state = self.read_state()
        for joint, q in out.items():
            i = JOINT_NAMES.index(joint)
            if not self.time_profile[i]:
                continue  # velocity-based: Profile_Velocity is capped when it is written
            T, ta = float(self.moving_time[i]), float(self.accel_time[i])
            cap = self.goal_check.speed(joint, q, float(state.position[i]), T, ta)
            if cap is not None and caps is not None:
                caps.append(cap)
        return out

    def write_positions(self, goals: Mapping[str, float], *, after: float | None = None) -> None:
        """Goal positions (rad) of arm joints, in one Sync Write, after ``check_goals``.

        ``after``: for a trajectory point, the seconds since the point before it
        (``math.inf`` for the first): its speed is checked from the joint's last goal at the
        points' rate, with the profile in force now, not from the present position (which
        lags a moving trajectory). A joint with no profile moves with the shortest one within
        ``velocity_limit``, written just before the goal."""
        caps: list[Cap] = []
        if after is not None:
            ok = {joint: self.goal_check.position(joint, v) for joint, v in goals.items()}
            state = self.last_state or self.read_state()
            for joint, q in ok.items():
                i = JOINT_NAMES.index(joint)
                if not self.time_profile[i]:
                    continue
                start = self.last_goals[i]
                start = float(state.position[i]) if not math.isfinite(start) else float(start)
                T, ta = float(self.moving_time[i]), float(self.accel_time[i])
                cap = self.goal_check.speed(joint, q, start, T, ta, after)
                caps += [cap] if cap is not None else []
        else:
            ok = self.check_goals(goals, caps)
        with self.lock:
            self._need_port()
            for cap in caps:
                m = self.motor(cap.joint)
                self._write_id(m.id, m.model_number, "Profile_Acceleration", 0)
                self._write_id(m.id, m.model_number, "Profile_Velocity",
                               round(cap.moving_time * 1000))  # fmt: skip
            self._sync_write.clearParam()
            for joint, q in ok.items():
                m = self.motor(joint)
                tick = ct.rad_to_ticks(q) + int(self.homing_offsets[JOINT_NAMES.index(joint)])
                self._sync_write.addParam(m.id, list(tick.to_bytes(4, "little", signed=True)))
            result = self._sync_write.txPacket()
            if result != self._sdk.COMM_SUCCESS:
                raise ConfigError(
                    f"sync write on {self.port_name}: {self._ph.getTxRxResult(result)}"
                )
            for joint, q in ok.items():
                self.last_goals[JOINT_NAMES.index(joint)] = q

    def write_gripper_pwm(self, pwm: float) -> None:
        """The gripper's Goal PWM (-885..885; positive opens, as the Interbotix API sends it)."""
        value = int(round(float(check_number(pwm, "gripper pwm", -885, 885))))
        m = self.motor("gripper")
        self._write_id(m.id, m.model_number, "Goal_PWM", value)

    def set_profile(
        self, moving_time: float, accel_time: float, joints: Iterable[str] | None = None
    ) -> None:
        """The time-based profile of arm joints: Profile_Velocity / _Acceleration in ms."""
        mt = check_number(moving_time, "moving_time", 0.0, 32.767, unit="s")
        at = check_number(accel_time, "accel_time", 0.0, 32.767, unit="s")
        names = ARM_JOINT_NAMES if joints is None else tuple(joints)
        with self.lock:
            for j in names:
                m, i = self.motor(j), JOINT_NAMES.index(j)
                if i >= 5:
                    raise ConfigError(
                        "set_profile is for the arm joints; the gripper runs in PWM mode"
                    )
                self._write_id(m.id, m.model_number, "Profile_Velocity", int(mt * 1000))
                self._write_id(m.id, m.model_number, "Profile_Acceleration", int(at * 1000))
                self.moving_time[i], self.accel_time[i] = (
                    int(mt * 1000) / 1000,
                    int(at * 1000) / 1000,
                )

    def info(self, servo_id: int) -> ServoInfo:
        """Model, firmware, mode, torque, position, temperature, voltage and errors of a servo."""
        model, fw = self.ping(servo_id)
        if model not in ct.TABLES:  # nothing more can be read: torque unknown, not "off"
            return ServoInfo(servo_id, self.joint_of(servo_id), model, "unknown", fw, "?", None,
                             math.nan, 0, math.nan, ())  # fmt: skip
        reg = lambda name: self._read_raw(servo_id, model, name)  # noqa: E731
        bits = reg("Hardware_Error_Status")
        offset = reg("Homing_Offset")
        return ServoInfo(
            servo_id,
            self.joint_of(servo_id),
            model,
            ct.MODEL_NAMES[model],
            fw,
            ct.OPERATING_MODES.get(reg("Operating_Mode"), str(reg("Operating_Mode"))),
            bool(reg("Torque_Enable")),
            ct.ticks_to_rad(reg("Present_Position") - offset),
            reg("Present_Temperature"),
            reg("Present_Input_Voltage") * ct.VOLTAGE_UNIT,
            tuple(hardware_error_names(bits)),
            offset,
        )

    def _read_raw(self, servo_id: int, model: int, name: str) -> int:
        # For diagnostics: an Alert bit must not stop the arm here, it is what we show.
        f = self._field(model, name)
        with self.lock:
            data, result, _ = self._ph.readTxRx(self._need_port(), servo_id, f.address, f.size)
        if result == self._sdk.COMM_SUCCESS:
            value, why = self._decode(f, data)
            if why is None:
                return value
            result = self._bad_reply(servo_id, why)
        raise self._fail(servo_id, result, f"a read of {name}")
