"""``rx150 hw check`` and ``rx150 hw restore``: the chain's EEPROM against the RX150's config.

``check_chain_config`` reads (writes nothing): which of the RX150's IDs answer at the motor
config's rate (1 Mbps), with which model and firmware, and every EEPROM item that differs from
the RX150's Interbotix configuration (``eeprom``). ``restore_chain`` writes the configuration
back: it finds servos at every standard rate and moves them to 1 Mbps, renumbers a servo whose
ID is not the RX150's where its model says which one it is, and writes every differing EEPROM
item. EEPROM is written only with the torque off; a servo that holds the arm is left alone
unless the owner says ``torque_off`` (the arm drops where it is not supported).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rx150_env.errors import ConfigError, ServoError
from rx150_env.hardware import control_table as ct
from rx150_env.hardware import eeprom
from rx150_env.hardware.driver import DEFAULT_BAUDRATE, DEFAULT_LATENCY_MS, RX150Driver
from rx150_env.hardware.rx150 import MOTORS

__all__ = ["ChainReport", "check_chain_config", "restore_chain"]


@dataclass
class ChainReport:
    """What ``check_chain_config`` found.

    Attributes:
        port: The port.
        found: RX150 ID -> (model number, firmware) of the servos that answered at 1 Mbps.
        problems: One line per ID that is missing or has the wrong model.
        differences: The EEPROM items that differ (``eeprom.Difference``).
        notes: Lines that are not differences (firmware, latency timer).
    """

    port: str
    found: dict[int, tuple[int, int]] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    differences: list[eeprom.Difference] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """``connect`` would take the chain: every servo there, no item it refuses (the items
        it rewrites may differ, as on a servo fresh from the factory)."""
        return not (self.problems or any(d.kept for d in self.differences))

    @property
    def configured(self) -> bool:
        """Every item is the RX150's already (as after a run or ``restore_chain``)."""
        return self.ok and not self.differences


def check_chain_config(port: str, *, latency_ms: float = DEFAULT_LATENCY_MS) -> ChainReport:
    """Read the six servos' IDs, models and EEPROM at 1 Mbps; write nothing."""
    drv = RX150Driver(port, DEFAULT_BAUDRATE, latency_ms=latency_ms, read_only=True)
    drv.open()
    report = ChainReport(port)
    try:
        for m in MOTORS:
            try:
                report.found[m.id] = drv.ping(m.id)
            except ServoError:
                report.problems.append(f"ID {m.id} ({m.name}) does not answer at 1000000 bps")
                continue
            model, fw = report.found[m.id]
            if model != m.model_number:
                report.problems.append(
                    f"ID {m.id} ({m.name}) is model {model} ({ct.MODEL_NAMES.get(model, '?')}), "
                    f"not {m.model_number} ({ct.MODEL_NAMES[m.model_number]})"
                )
                continue
            report.differences += eeprom.compare(m, drv.read_eeprom(m.id, m.model_number))
            if fw < 42:
                report.notes.append(f"ID {m.id} ({m.name}): firmware V{fw}, needs V42 or later")
        if report.problems:  # who answers instead: a renumbered servo
            for sid, (model, _) in drv.scan().items():
                if sid not in {m.id for m in MOTORS}:
                    report.problems.append(
                        f"ID {sid} ({ct.MODEL_NAMES.get(model, f'model {model}')}) answers: not "
                        "an RX150 ID (rx150 hw restore renumbers it where its model tells)"
                    )
        drv.check_bus_setup({})  # the latency timer: a warning in drv.warnings
        report.notes += drv.warnings
    finally:
        drv.close(torque_off=False)
    return report


def _ensure_torque_off(drv: RX150Driver, sid: int, model: int, torque_off: bool,
                       done: list[str]) -> None:  # fmt: skip
    if not drv.read_id(sid, model, "Torque_Enable"):
        return
    if not torque_off:
        raise ConfigError(
            f"servo {sid} has its torque on, and EEPROM is written only with the torque off: "
            "support the arm, then run rx150 hw restore again with --torque-off"
        )
    drv.write_id(sid, model, "Torque_Enable", 0)
    done.append(f"servo {sid}: torque off")


def restore_chain(
    port: str, *, torque_off: bool = False, latency_ms: float = DEFAULT_LATENCY_MS
) -> list[str]:
    """Put the chain back to the RX150's configuration; return one line per change.

    Raises:
        ConfigError: a servo holds torque and ``torque_off`` is False (nothing written to it),
            or a renumbering is ambiguous (two servos of a model for one missing ID).
    """
    drv = RX150Driver(port, DEFAULT_BAUDRATE, latency_ms=latency_ms)
    drv.open()
    done: list[str] = []
    try:
        # 1. Servos at another rate: each moved to the motor config's 1 Mbps.
        target = next(c for c, r in ct.BAUD_RATES.items() if r == DEFAULT_BAUDRATE)
        for bps in sorted(ct.BAUD_RATES.values(), reverse=True):
            if bps == DEFAULT_BAUDRATE:
                continue
            try:
                drv.set_port_baudrate(bps)
            except ConfigError:  # a rate this port cannot run (a pty at 4.5 Mbps)
                continue
            for sid, (model, _) in drv.scan().items():
                if model not in ct.TABLES:
                    continue
                _ensure_torque_off(drv, sid, model, torque_off, done)
                drv.write_id(sid, model, "Baud_Rate", target)
                done.append(f"servo {sid}: Baud_Rate {bps} -> {DEFAULT_BAUDRATE} bps")
        drv.set_port_baudrate(DEFAULT_BAUDRATE)
        # 2. IDs: a servo at an ID the RX150 does not use takes the missing ID of its model.
        found = drv.scan()
        want = {m.id: m for m in MOTORS}
        for model in sorted({m.model_number for m in MOTORS}):
            missing = [i for i, m in want.items() if m.model_number == model and i not in found]
            extra = sorted(i for i, (mn, _) in found.items() if mn == model and i not in want)
            if not missing or not extra:
                continue
            if len(missing) != len(extra):
                raise ConfigError(
                    f"IDs {missing} ({ct.MODEL_NAMES[model]}) are missing and IDs {extra} of "
                    "that model answer: which is which cannot be told; set them one servo at a "
                    "time (DYNAMIXEL Wizard 2.0)"
                )
            for old, new in zip(extra, missing, strict=True):
                _ensure_torque_off(drv, old, model, torque_off, done)
                drv.change_id(old, model, new)
                done.append(f"servo {old}: ID {old} -> {new} ({want[new].name})")
        # 3. Every differing EEPROM item of the six servos.
        for m in MOTORS:
            try:
                model, _ = drv.ping(m.id)
            except ServoError:
                continue  # reported by the check that follows
            if model != m.model_number:
                continue
            values = drv.read_eeprom(m.id, m.model_number)
            for d in eeprom.compare(m, values):
                _ensure_torque_off(drv, m.id, m.model_number, torque_off, done)
                value = d.wanted
                if d.register == "Drive_Mode":
                    value |= values["Drive_Mode"] & ct.DRIVE_TIME_PROFILE
                drv.write_id(m.id, m.model_number, d.register, value)
                done.append(f"servo {m.id} ({m.name}): {d.register} {d.value} -> {value}")
    finally:
        drv.close(torque_off=False)
    return done
