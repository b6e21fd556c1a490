"""A simulated RX150 servo chain: six Dynamixel servos answering Protocol 2.0 on a pseudo-terminal.

``SimulatedChain`` opens a pseudo-terminal (a serial port that exists only in software; the
driver, the SDK's examples or any Dynamixel tool open its ``port``, e.g. ``/dev/pts/7``) and
answers on it as the arm's servos would (``rx150_env.hardware.rx150.MOTORS``: IDs 1-6, three
XM430-W350 then three XL430-W250), byte for byte:

* **Control tables** (``rx150_env.hardware.control_table``): reads of any range of the table,
  writes of whole items only, read-only items and EEPROM items while torque is on refused
  (Access Error), values outside an item's range refused (Data Range Error), goal positions
  outside the position limits refused (Data Limit Error).
* **Instructions**: ping (unicast and broadcast), read, write, reg write / action, sync read,
  sync write, bulk read, bulk write, reboot (clears a hardware error, RAM back to its initial
  values, silent for ``REBOOT_TIME``), clear; factory reset is refused (Result Fail: a real one
  would put every servo on ID 1 at 57600 bps); anything else is an Instruction Error. A packet
  with a bad CRC is answered with a CRC Error. Status Return Level and the Secondary ID are
  honoured.
* **Timing**: each reply waits the servo's Return Delay Time (2 us units, 250 = 0.5 ms at the
  factory); a servo whose Baud Rate differs from the port's speed ignores the bus (it would see
  garbage); a new baud rate applies after the reply.
* **Physics**: the servos drive a ``SimulatedXSDriver`` (the Interbotix mirror's simulated
  servos and MuJoCo, ``rx150_env.interbotix.sim.driver``) stepped at wall-clock speed in a
  background thread: a written goal position starts the servo's profile (time-based with
  Drive Mode bit 2, else velocity-based from Profile Velocity / Acceleration), PWM, velocity and
  current goals act in their modes, and present position, velocity, current (XM430) or load
  (XL430) are read from the simulation. Drive Mode bit 0 mirrors positions about 2048, so the
  three pitch joints agree with the robot's convention only once the motor config is written.
* **Faults on request** (``inject``): ``silent`` (the servo stops answering), ``bad_crc`` (its
  replies carry a wrong CRC), ``drop_byte`` (a byte of each reply is lost), ``slow`` (replies
  come ``delay`` s late), ``short`` (a reply carries half the data asked for, with a valid
  CRC), ``wild`` (a reply's data bytes are all 0x7F, with a valid CRC: values no servo
  reports), ``overload`` / ``overheating`` / ``voltage`` (the hardware error bit
  is set, torque goes off as Shutdown says, and every status packet carries the Alert bit until
  a reboot). A fault lasts for ``count`` replies, or until ``clear_faults``. ``unplug`` makes
  the port vanish (an unplugged adapter: every client read and write fails).

Power-on state: the factory control table with the IDs and the 1 Mbps baud rate of the arm,
torque off (the arm rests where it is), Drive Mode 0 and Return Delay Time 250 until the
driver writes the motor config.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import math
import os
import select
import termios
import threading
import time
import tty
from dataclasses import dataclass

from rx150_env.arm.kinematics import FINGER_LIMITS
from rx150_env.errors import ConfigError, check_choice, check_number
from rx150_env.hardware import control_table as ct
from rx150_env.hardware.protocol import (
    ALERT_BIT,
    BROADCAST_ID,
    ErrorNumber,
    Instruction,
    Packet,
    PacketReader,
    from_le,
    status_packet,
    to_le,
)
from rx150_env.hardware.rx150 import MOTORS, Motor
from rx150_env.interbotix.sim.driver import SimulatedXSDriver

__all__ = [
    "SimulatedChain",
    "SimulatedServo",
    "FAULTS",
    "HARDWARE_FAULTS",
    "REBOOT_TIME",
    "SIM_LATENCY_MS",
]

_log = logging.getLogger("rx150_env.hardware")
#: Faults ``SimulatedChain.inject`` accepts.
FAULTS = ("silent", "bad_crc", "drop_byte", "slow", "short", "wild", "overload", "overheating",
          "voltage")  # fmt: skip
#: The faults that are hardware errors: fault -> Hardware Error Status bit.
HARDWARE_FAULTS = {"voltage": 0x01, "overheating": 0x04, "overload": 0x20}
#: Seconds a rebooted servo stays silent.
REBOOT_TIME = 0.05
#: The ``latency_ms`` to give ``RX150Driver`` (``open_port``) on a simulated chain: its replies
#: come from a Python thread that a loaded machine may not run for tens of milliseconds, far
#: past the SDK's U2D2 timeout (2 * 16 + 2 ms); 250 ms makes it about half a second.
SIM_LATENCY_MS = 250.0
#: Simulated seconds the physics thread steps per hold of the driver's lock, so a packet
#: waits at most that long (a few MuJoCo steps) when the physics is catching up.
_PHYSICS_SLICE = 0.004
_TABLE_END = 148
_STALL = {1020: 4.1, 1060: 1.5}  # N m at 12 V (FACTS.md §9)
# Finger metres per radian of gripper horn (22 mm of travel over 1.646 rad; the simulated
# driver's crank model), to turn the finger force it reports into horn torque.
_LEVER = (FINGER_LIMITS[1] - FINGER_LIMITS[0]) / (1.2680 + 0.3779)
_TERMIOS_BAUD = {
    getattr(termios, f"B{rate}"): rate
    for rate in ct.BAUD_RATES.values()
    if hasattr(termios, f"B{rate}")
}


@dataclass
class _Fault:
    kind: str
    count: int | None
    delay: float


class SimulatedServo:
    """One servo's control table and state (no physics: the chain maps it to a joint).

    Args:
        motor: The motor config entry (name, ID, model).
        index: The joint index of the simulated driver (``waist`` = 0 ... ``gripper`` = 5).
    """

    def __init__(self, motor: Motor, index: int) -> None:
        self.motor = motor
        self.index = index
        self.model_number = motor.model_number
        self.fields = ct.table(motor.model_number)
        self._by_address = {f.address: f for f in self.fields.values()}
        self.mem = bytearray(_TABLE_END)
        self.registered: tuple[int, bytes] | None = None
        self.faults: list[_Fault] = []
        self.silent_until = 0.0
        self.power_on()

    def power_on(self, keep_eeprom: bool = False) -> None:
        """Initial values (the RAM area only with ``keep_eeprom``, as after a reboot)."""
        for f in self.fields.values():
            if not (keep_eeprom and f.eeprom):
                self.mem[f.address : f.address + f.size] = to_le(f.initial, f.size)
        if not keep_eeprom:
            self.set("Model_Number", self.model_number)
            self.set("ID", self.motor.id)
            self.set("Baud_Rate", self.motor.baud_rate)
        self.registered = None

    @property
    def id(self) -> int:
        """The servo's ID (register 7)."""
        return self.mem[7]

    def get(self, name: str) -> int:
        """A register's value."""
        f = self.fields[name]
        return from_le(bytes(self.mem[f.address : f.address + f.size]), f.signed)

    def set(self, name: str, value: int) -> None:
        """Store a register's value (no checks, no side effects)."""
        f = self.fields[name]
        self.mem[f.address : f.address + f.size] = to_le(int(value), f.size)

    def items(self, address: int, data: bytes) -> list[tuple[str, int]] | ErrorNumber:
        """Split a write into whole items, or the error a servo answers it with."""
        out = []
        pos = address
        end = address + len(data)
        if not data:
            return ErrorNumber.DATA_LENGTH
        while pos < end:
            f = self._by_address.get(pos)
            if f is None:
                return ErrorNumber.ACCESS
            if pos + f.size > end:
                return ErrorNumber.DATA_LENGTH
            value = from_le(data[pos - address : pos - address + f.size], f.signed)
            if not f.writable:
                return ErrorNumber.ACCESS
            if f.eeprom and self.get("Torque_Enable"):
                return ErrorNumber.ACCESS  # EEPROM is locked while torque is on
            if (f.low is not None and value < f.low) or (f.high is not None and value > f.high):
                return ErrorNumber.DATA_RANGE
            out.append((f.name, value))
            pos += f.size
        return out


class SimulatedChain:
    """The RX150's six servos on a pseudo-terminal, moved by MuJoCo.

    Args:
        scene: Shipped MJCF scene of the simulated arm.
        start_pose: Where the arm rests at power-on (``"sleep"`` or ``"home"``).
        record: Keep the simulated driver's 100 Hz joint log (``driver.joint_log()``).

    Use as a context manager (``with SimulatedChain() as chain: ... chain.port``), or call
    ``start()`` and ``close()``.
    """

    def __init__(
        self, scene: str = "scene", start_pose: str = "sleep", record: bool = True
    ) -> None:
        self.driver = SimulatedXSDriver(robot_name="rx150", scene=scene, start_pose=start_pose,
                                        record=record)  # fmt: skip
        self.servos = [SimulatedServo(m, i) for i, m in enumerate(MOTORS)]
        self.packets = 0  # instruction packets received
        self.crc_errors = 0  # of them with a bad CRC
        #: Instruction code -> how many packets of it arrived (``Instruction``).
        self.instructions: collections.Counter[int] = collections.Counter()
        self.error: BaseException | None = None
        #: Whether ``unplug`` ran.
        self.unplugged = False
        self._lock = threading.RLock()
        self._write_lock = threading.Lock()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._master = self._slave = -1
        self.port = ""
        self._t0 = time.monotonic()
        drv = self.driver
        # Power-on: torque off everywhere, the gripper in position mode (Operating Mode 3) and
        # no profile (Profile Velocity 0: a goal is a step) until the driver writes its own.
        drv.torque_enable("group", "all", False)
        drv.set_operating_modes("single", "gripper", "position")
        drv.profile.set_times(list(range(5)), 0.0, 0.0)

    # ----- life cycle --------------------------------------------------------------------
    def start(self) -> str:
        """Open the pseudo-terminal and start the physics and bus threads; return the port."""
        if self._threads:
            return self.port
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)  # bytes such as 0x0D or 0x11 pass unchanged
        tty.setraw(self._master)
        attrs = termios.tcgetattr(self._slave)
        attrs[4] = attrs[5] = termios.B1000000
        termios.tcsetattr(self._slave, termios.TCSANOW, attrs)
        self.port = os.ttyname(self._slave)
        self._t0 = time.monotonic()
        for target, name in (
            (self._physics, "rx150-chain-physics"),
            (self._serve, "rx150-chain-bus"),
        ):
            t = threading.Thread(target=target, name=name, daemon=True)
            t.start()
            self._threads.append(t)
        return self.port

    def close(self) -> None:
        """Stop the threads and close the pseudo-terminal."""
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2.0)
        self._threads = []
        self._close_pty()

    def _close_pty(self) -> None:
        for fd in (self._master, self._slave):
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._master = self._slave = -1

    def unplug(self) -> None:
        """The adapter vanishes (a U2D2 pulled out of its USB socket): the pseudo-terminal
        closes, and every read and write of a client that holds the port fails (EIO, as
        pyserial reports an unplugged adapter). The servos stay as they were (their
        registers can still be read here), moving to their last goals."""
        self._stop.set()
        self._close_pty()
        self.unplugged = True

    def __enter__(self) -> SimulatedChain:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def time(self) -> float:
        """Seconds since the chain started."""
        return time.monotonic() - self._t0

    # ----- faults ------------------------------------------------------------------------
    def servo(self, servo_id: int) -> SimulatedServo:
        """The servo with ID ``servo_id``."""
        for s in self.servos:
            if s.id == servo_id:
                return s
        raise ConfigError(f"servo_id must be one of {[s.id for s in self.servos]}; got {servo_id}")

    def inject(
        self, servo_id: int, fault: str, count: int | None = None, delay: float = 0.1
    ) -> None:
        """Make servo ``servo_id`` misbehave: ``fault`` is one of ``FAULTS``.

        Args:
            count: For the reply faults, how many replies it affects (None: until cleared).
            delay: For ``slow``: how late each reply comes (s); to read as a timeout it must
                exceed the driver's packet timeout (``RX150Driver.packet_timeout``).
        """
        check_choice(fault, "fault", FAULTS)
        if count is not None:
            check_number(count, "count", 1, integer=True)
        check_number(delay, "delay", 0.0, 5.0, unit="s")
        with self._lock:
            s = self.servo(servo_id)
            if fault in HARDWARE_FAULTS:
                self._hardware_error(s, HARDWARE_FAULTS[fault])
            else:
                s.faults.append(_Fault(fault, count, float(delay)))

    def clear_faults(self, servo_id: int | None = None) -> None:
        """End the reply faults of one servo (or all); hardware errors need a reboot."""
        with self._lock:
            for s in self.servos if servo_id is None else [self.servo(servo_id)]:
                s.faults.clear()

    def _hardware_error(self, s: SimulatedServo, bits: int) -> None:
        s.set("Hardware_Error_Status", s.get("Hardware_Error_Status") | bits)
        if bits & 0x01:
            s.set("Present_Input_Voltage", 90)  # 9.0 V: below either model's minimum
        if bits & 0x04:
            s.set("Present_Temperature", s.get("Temperature_Limit") + 5)
        if bits & s.get("Shutdown"):
            self._set_torque(s, False)

    # ----- physics -----------------------------------------------------------------------
    def _physics(self) -> None:
        # The bus comes first: after a stall (a loaded machine) the physics catches up in
        # short slices, releasing the driver's lock (and the GIL) between them, so the bus
        # thread answers a packet within a slice instead of after the whole catch-up.
        drv = self.driver
        try:
            while not self._stop.is_set():
                target = self.time
                t = drv.time
                while t < target - 0.5 * drv.dt and not self._stop.is_set():
                    t = min(target, t + _PHYSICS_SLICE)
                    drv.advance_to(t)
                    time.sleep(0)  # let a waiting bus thread take the lock
                self._stop.wait(0.001)
        except BaseException as exc:  # the bus goes on answering; reads show the last state
            self.error = exc
            _log.error("simulated chain: physics stopped: %s", exc)

    def _sign(self, s: SimulatedServo) -> int:
        # +1 where the servo's counting direction is the robot's: a joint whose motor config
        # reverses it counts the other way until Drive Mode bit 0 says so.
        physical = -1 if s.motor.drive_mode & ct.DRIVE_REVERSE else 1
        return physical * (-1 if s.get("Drive_Mode") & ct.DRIVE_REVERSE else 1)

    def _refresh(self, s: SimulatedServo) -> None:
        """Present values from the simulation."""
        _, pos, vel, eff = self.driver.joint_states()
        i, sign = s.index, self._sign(s)
        q, v, tau = pos[i], vel[i], eff[i]
        if i == 5:
            tau *= _LEVER  # finger force (N) -> horn torque (N m)
        s.set("Present_Position", ct.CENTER_TICK + round(sign * q / ct.RAD_PER_TICK)
              + s.get("Homing_Offset"))  # fmt: skip
        s.set("Position_Trajectory", s.get("Present_Position"))
        s.set("Present_Velocity", round(sign * v / ct.VELOCITY_UNIT))
        frac = max(-1.0, min(1.0, sign * tau / _STALL.get(s.model_number, 1.5)))
        if s.model_number == 1020:
            s.set("Present_Current", round(frac * 2300.0 / ct.CURRENT_UNIT))
        else:
            s.set("Present_Load", round(frac * 1000.0))
        mode = ct.OPERATING_MODES.get(s.get("Operating_Mode"), "")
        pwm = s.get("Goal_PWM") if mode == "pwm" else round(frac * 885)
        s.set("Present_PWM", pwm if s.get("Torque_Enable") else 0)
        s.set("Moving", int(abs(s.get("Present_Velocity")) > s.get("Moving_Threshold")))
        s.set("Realtime_Tick", int(self.time * 1000) % 32768)

    def _present_q(self, s: SimulatedServo) -> float:
        _, pos, _, _ = self.driver.joint_states()
        return pos[s.index]

    def _set_torque(self, s: SimulatedServo, on: bool) -> None:
        s.set("Torque_Enable", int(on))
        self.driver.torque_enable("single", s.motor.name, on)
        if on:  # torque on holds the present position: Goal Position follows
            self._refresh(s)
            s.set("Goal_Position", s.get("Present_Position"))

    # ----- writes ------------------------------------------------------------------------
    def _write(self, s: SimulatedServo, address: int, data: bytes) -> int:
        """Apply a write; return the error number of the status packet."""
        items = s.items(address, data)
        if isinstance(items, ErrorNumber):
            return items
        for name, value in items:
            err = self._apply(s, name, value)
            if err:
                return err
        return ErrorNumber.NONE

    def _apply(self, s: SimulatedServo, name: str, value: int) -> int:
        drv, joint = self.driver, s.motor.name
        mode = ct.OPERATING_MODES.get(s.get("Operating_Mode"), "")
        torque = bool(s.get("Torque_Enable"))
        if name == "Torque_Enable":
            if value and s.get("Hardware_Error_Status"):
                return ErrorNumber.RESULT_FAIL  # only a reboot clears a shutdown
            self._set_torque(s, bool(value))
        elif name == "Operating_Mode":
            if value not in ct.MODEL_MODES[s.model_number]:
                return ErrorNumber.DATA_RANGE
            sim_mode = ct.OPERATING_MODES[value]
            try:
                drv.set_operating_modes("single", joint, sim_mode)
            except ConfigError as exc:  # a mode the simulated servo cannot run
                _log.warning("simulated chain: servo %d: %s", s.id, exc)
                return ErrorNumber.RESULT_FAIL
            s.set(name, value)
            self._profile_times(s)
        elif name == "Goal_Position":
            lo, hi = s.get("Min_Position_Limit"), s.get("Max_Position_Limit")
            if mode in ("position", "current_based_position") and not lo <= value <= hi:
                return ErrorNumber.DATA_LIMIT
            s.set(name, value)
            if torque and mode in ("position", "ext_position", "current_based_position"):
                q = (
                    self._sign(s)
                    * (value - s.get("Homing_Offset") - ct.CENTER_TICK)
                    * ct.RAD_PER_TICK
                )
                if not s.get("Drive_Mode") & ct.DRIVE_TIME_PROFILE:
                    self._velocity_profile(s, abs(q - self._present_q(s)))
                drv.write_joint_command(joint, q)
        elif name == "Goal_PWM":
            if abs(value) > s.get("PWM_Limit"):
                return ErrorNumber.DATA_LIMIT
            s.set(name, value)
            if torque and mode == "pwm":
                drv.write_joint_command(joint, self._sign(s) * value)
        elif name == "Goal_Velocity":
            if abs(value) > s.get("Velocity_Limit"):
                return ErrorNumber.DATA_LIMIT
            s.set(name, value)
            if torque and mode == "velocity":
                drv.write_joint_command(joint, self._sign(s) * value)
        elif name == "Goal_Current":
            if abs(value) > s.get("Current_Limit"):
                return ErrorNumber.DATA_LIMIT
            s.set(name, value)
            if torque and mode == "current":
                drv.write_joint_command(joint, self._sign(s) * value * ct.CURRENT_UNIT)
        else:
            s.set(name, value)
            if name in ("Profile_Velocity", "Profile_Acceleration", "Drive_Mode"):
                self._profile_times(s)
            elif name == "Position_P_Gain":
                drv.set_registers("single", joint, name, value)
        return ErrorNumber.NONE

    def _profile_times(self, s: SimulatedServo) -> None:
        # Time-based: the registers are the move and ramp times in ms.
        if s.index < 5 and s.get("Drive_Mode") & ct.DRIVE_TIME_PROFILE:
            pv, pa = s.get("Profile_Velocity"), s.get("Profile_Acceleration")
            self.driver.profile.set_times(s.index, pv / 1000.0, min(pa, pv) / 1000.0)

    def _velocity_profile(self, s: SimulatedServo, distance: float) -> None:
        # Velocity-based: a trapezoid at Profile Velocity with Profile Acceleration ramps
        # (0 = unlimited), turned into the move and ramp times of this goal.
        if s.index >= 5:
            return
        v = s.get("Profile_Velocity") * ct.VELOCITY_UNIT
        a = s.get("Profile_Acceleration") * ct.ACCELERATION_UNIT
        if v <= 0.0 or distance <= 0.0:
            moving, ramp = 0.0, 0.0
        elif a <= 0.0:
            moving, ramp = distance / v, 0.0
        elif distance < v * v / a:  # triangular: never reaches Profile Velocity
            ramp = math.sqrt(distance / a)
            moving = 2.0 * ramp
        else:
            ramp = v / a
            moving = distance / v + ramp
        self.driver.profile.set_times(s.index, moving, ramp)

    # ----- the bus -----------------------------------------------------------------------
    def _port_baud(self) -> int | None:
        try:
            return _TERMIOS_BAUD.get(termios.tcgetattr(self._slave)[5])
        except (termios.error, OSError):
            return None

    def _serve(self) -> None:
        reader = PacketReader()
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([self._master], [], [], 0.05)
                if not ready:
                    continue
                data = os.read(self._master, 4096)
            except OSError:
                if self._stop.is_set():
                    return
                time.sleep(0.01)
                continue
            for pkt in reader.feed(data):
                try:
                    self._handle(pkt)
                except Exception as exc:  # a bug must not kill the bus thread silently
                    _log.exception("simulated chain: packet %s failed: %s", pkt, exc)

    def _listening(self) -> list[SimulatedServo]:
        baud = self._port_baud()
        now = time.monotonic()
        return [
            s
            for s in sorted(self.servos, key=lambda s: s.id)
            if now >= s.silent_until
            and (baud is None or ct.BAUD_RATES.get(s.get("Baud_Rate")) == baud)
        ]

    def _reply(self, s: SimulatedServo, error: int = 0, params: bytes = b"") -> None:
        if s.get("Hardware_Error_Status"):
            error |= ALERT_BIT
        for f in s.faults:  # replies with a valid CRC that are still wrong
            if f.kind == "short" and params:
                params = params[: len(params) // 2]
            elif f.kind == "wild" and params:
                params = b"\x7f" * len(params)
        raw = bytearray(status_packet(s.id, error, params))
        delay = s.get("Return_Delay_Time") * ct.RETURN_DELAY_UNIT
        for f in list(s.faults):
            if f.kind == "silent":
                raw = bytearray()
            elif f.kind == "slow":
                delay += f.delay
            elif f.kind == "bad_crc" and raw:
                raw[-1] ^= 0x5A
            elif f.kind == "drop_byte" and raw:
                del raw[len(raw) // 2]
            if f.count is not None:
                f.count -= 1
                if f.count <= 0:
                    s.faults.remove(f)
        if not raw:
            return
        if delay > 1e-3:  # a late reply must not hold up the other servos on the bus
            timer = threading.Timer(delay, self._send, (bytes(raw),))
            timer.daemon = True
            timer.start()
        else:
            if delay > 0:
                time.sleep(delay)
            self._send(bytes(raw))

    def _send(self, raw: bytes) -> None:
        with self._write_lock:
            if self._master >= 0 and not self._stop.is_set():
                try:
                    os.write(self._master, raw)
                except OSError:
                    pass

    def _handle(self, pkt: Packet) -> None:
        self.packets += 1
        self.instructions[pkt.instruction] += 1
        with self._lock:
            servos = self._listening()
            if not pkt.crc_ok:
                self.crc_errors += 1
                for s in servos:
                    if s.id == pkt.id:
                        self._reply(s, ErrorNumber.CRC)
                return
            if pkt.id == BROADCAST_ID:
                self._broadcast(pkt, servos)
                return
            target = [s for s in servos if s.id == pkt.id]
            shadow = [s for s in servos if s.get("Secondary_ID") == pkt.id and s.id != pkt.id]
            for s in target:
                self._unicast(s, pkt, answer=True)
            for s in shadow:  # a Secondary ID executes without answering
                self._unicast(s, pkt, answer=False)

    def _answer_level(self, s: SimulatedServo, inst: int) -> bool:
        level = s.get("Status_Return_Level")
        if inst == Instruction.PING:
            return True
        if inst == Instruction.READ:
            return level >= 1
        return level >= 2

    def _unicast(self, s: SimulatedServo, pkt: Packet, answer: bool) -> None:
        inst, p = pkt.instruction, pkt.params
        answer = answer and self._answer_level(s, inst)
        error: int = ErrorNumber.NONE
        params = b""
        new_baud = None
        if inst == Instruction.PING:
            params = to_le(s.model_number, 2) + bytes([s.get("Firmware_Version")])
        elif inst == Instruction.READ:
            if len(p) != 4:
                error = ErrorNumber.DATA_LENGTH
            else:
                data = self._read(s, from_le(p[0:2]), from_le(p[2:4]))
                error, params = (data, b"") if isinstance(data, ErrorNumber) else (0, data)
        elif inst == Instruction.WRITE:
            old = s.get("Baud_Rate")
            error = (
                ErrorNumber.DATA_LENGTH if len(p) < 3 else self._write(s, from_le(p[0:2]), p[2:])
            )
            if s.get("Baud_Rate") != old:
                new_baud, _ = s.get("Baud_Rate"), s.set("Baud_Rate", old)
        elif inst == Instruction.REG_WRITE:
            if len(p) < 3:
                error = ErrorNumber.DATA_LENGTH
            else:
                s.registered = (from_le(p[0:2]), bytes(p[2:]))
                s.set("Registered_Instruction", 1)
        elif inst == Instruction.ACTION:
            error = self._action(s)
        elif inst == Instruction.REBOOT:
            if answer:
                self._reply(s, 0)
            self._reboot(s)
            return
        elif inst == Instruction.FACTORY_RESET:
            _log.warning("simulated chain: servo %d refused a factory reset", s.id)
            error = ErrorNumber.RESULT_FAIL
        elif inst == Instruction.CLEAR:
            error = ErrorNumber.RESULT_FAIL if s.get("Moving") else ErrorNumber.NONE
        else:
            error = ErrorNumber.INSTRUCTION
        if answer:
            self._reply(s, error, params)
        if new_baud is not None:
            s.set("Baud_Rate", new_baud)

    def _broadcast(self, pkt: Packet, servos: list[SimulatedServo]) -> None:
        inst, p = pkt.instruction, pkt.params
        by_id = {s.id: s for s in servos}
        if inst == Instruction.PING:
            for s in servos:
                self._unicast(s, pkt, answer=True)
        elif inst == Instruction.SYNC_READ and len(p) >= 4:
            addr, length = from_le(p[0:2]), from_le(p[2:4])
            for sid in p[4:]:
                if sid in by_id:
                    data = self._read(by_id[sid], addr, length)
                    if isinstance(data, ErrorNumber):
                        self._reply(by_id[sid], data)
                    else:
                        self._reply(by_id[sid], 0, data)
        elif inst == Instruction.SYNC_WRITE and len(p) >= 4:
            addr, length = from_le(p[0:2]), from_le(p[2:4])
            for k in range(4, len(p) - length, length + 1):
                s = by_id.get(p[k])
                if s is not None:
                    self._write(s, addr, p[k + 1 : k + 1 + length])
        elif inst == Instruction.BULK_READ:
            for k in range(0, len(p) - 4, 5):
                s = by_id.get(p[k])
                if s is not None:
                    data = self._read(s, from_le(p[k + 1 : k + 3]), from_le(p[k + 3 : k + 5]))
                    if isinstance(data, ErrorNumber):
                        self._reply(s, data)
                    else:
                        self._reply(s, 0, data)
        elif inst == Instruction.BULK_WRITE:
            k = 0
            while k + 5 <= len(p):
                sid, addr, length = p[k], from_le(p[k + 1 : k + 3]), from_le(p[k + 3 : k + 5])
                if sid in by_id:
                    self._write(by_id[sid], addr, p[k + 5 : k + 5 + length])
                k += 5 + length
        else:  # write, reg write, action, reboot, ...: every servo executes, none answers
            for s in servos:
                self._unicast(s, pkt, answer=False)

    def _read(self, s: SimulatedServo, address: int, length: int) -> bytes | ErrorNumber:
        if length < 1 or address + length > _TABLE_END:
            return ErrorNumber.ACCESS
        self._refresh(s)
        return bytes(s.mem[address : address + length])

    def _action(self, s: SimulatedServo) -> int:
        if s.registered is None:
            return ErrorNumber.INSTRUCTION
        address, data = s.registered
        s.registered = None
        s.set("Registered_Instruction", 0)
        return self._write(s, address, data)

    def _reboot(self, s: SimulatedServo) -> None:
        self._set_torque(s, False)
        s.power_on(keep_eeprom=True)
        mode = ct.OPERATING_MODES[s.get("Operating_Mode")]
        self.driver.set_operating_modes("single", s.motor.name, mode)
        self._profile_times(s)
        s.silent_until = time.monotonic() + REBOOT_TIME
