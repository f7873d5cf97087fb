"""Battery: state of charge, voltage sag under the thrusters' current, thrust falling with voltage.

Pure functions of the boat file's ``battery:`` section (``BatteryConfig``), SI units (A, V, s):

- ``battery_current(thrusts, cfg)``: the pack current (A) for the thrust (N) each thruster
  delivers, from the per-thruster tables [[thrust_N, current_A], ...] (linear interpolation,
  held at the end rows), plus the electronics' ``hotel_current_a``.
- ``open_circuit_voltage(soc, cfg)``: ``cells`` x the cell curve ``ocv_curve`` at ``soc``.
- ``terminal_voltage(soc, current, cfg)``: the equivalent circuit of an open-circuit source
  behind an internal resistance, ``V = OCV(soc) - I R`` (the zeroth-order Thevenin model of
  Plett, *Battery Management Systems* vol. 1, 2015, Sec. 2.1-2.4: no RC branches, no hysteresis),
  never below 0.
- ``soc_step(soc, current, dt, cfg)``: coulomb counting, ``soc - I dt / (3.6 capacity_mah)``,
  clipped to [0, 1].
- ``thrust_factor(voltage, cfg)``: thrust at a fixed command relative to the boat file's thrust
  table, ``(V / reference_voltage_v) ** voltage_exponent``.  At a fixed ESC duty cycle the motor
  speed follows the supply voltage and a fixed-pitch propeller's thrust goes as the square of its
  speed (``T = rho D^4 K_T n^2``, Fossen 2021 Sec. 9.1), so an ideal motor gives exponent 2;
  winding resistance and the ESC's current limit make real thrusters less sensitive: Blue
  Robotics' T200 chart (full throttle at 10, 12, 14 and 16 V) fits exponent 1.25 within 2 %.

``Battery`` holds one pack's state for a simulation loop; ``momentum_current`` estimates a
thruster's current table where no chart exists (ideal actuator disc, Fossen 2021 Sec. 9.1).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from wakefield.config.boat import BatteryConfig

AS_PER_MAH = 3.6  # ampere-seconds per milliampere-hour


def open_circuit_voltage(soc: float, cfg: BatteryConfig) -> float:
    """Pack open-circuit voltage (V) at state of charge ``soc`` (0..1, clipped)."""
    s, v = np.asarray(cfg.ocv_curve, dtype=float).T
    return float(cfg.cells * np.interp(min(1.0, max(0.0, float(soc))), s, v))


def thruster_current(name: str, thrust: float, cfg: BatteryConfig) -> float:
    """Current (A) thruster ``name`` draws while delivering ``thrust`` (N); 0 without a table."""
    rows = cfg.thruster_current.get(name)
    if not rows:
        return 0.0
    t, i = np.asarray(rows, dtype=float).T
    return float(np.interp(float(thrust), t, i))


def battery_current(thrusts: Mapping[str, float], cfg: BatteryConfig) -> float:
    """Pack current (A, >= 0) for the thrust (N) of each thruster, plus the hotel load."""
    return cfg.hotel_current_a + sum(thruster_current(n, f, cfg) for n, f in thrusts.items())


def terminal_voltage(soc: float, current: float, cfg: BatteryConfig) -> float:
    """Terminal voltage (V) at ``soc`` while ``current`` (A) is drawn: OCV - I R, >= 0."""
    return max(0.0, open_circuit_voltage(soc, cfg) - float(current) * cfg.internal_resistance_ohm)


def soc_step(soc: float, current: float, dt: float, cfg: BatteryConfig) -> float:
    """State of charge after drawing ``current`` (A) for ``dt`` (s)."""
    drawn = float(current) * float(dt) / (AS_PER_MAH * cfg.capacity_mah)
    return min(1.0, max(0.0, float(soc) - drawn))


def thrust_factor(voltage: float, cfg: BatteryConfig) -> float:
    """Thrust at a fixed command / thrust of the table: ``(V / V_ref) ** voltage_exponent``."""
    if voltage <= 0:
        return 0.0
    return float((float(voltage) / cfg.reference_voltage_v) ** cfg.voltage_exponent)


def momentum_current(
    thrust: float, radius: float, voltage: float, efficiency: float, rho: float = 1000.0
) -> float:
    """Current (A) of an ideal actuator disc of ``radius`` (m) producing ``thrust`` (N) in a
    fluid of density ``rho``, with an overall (propeller x motor x ESC) ``efficiency``:
    ``P = |T|^1.5 / sqrt(2 rho A) / efficiency`` (momentum theory, zero advance speed), I = P/V."""
    area = math.pi * radius**2
    power = abs(float(thrust)) ** 1.5 / math.sqrt(2.0 * rho * area) / efficiency
    return power / voltage


@dataclass
class Battery:
    """One pack's state: ``step`` it with the thrusters' thrust over ``dt``."""

    cfg: BatteryConfig
    soc: float = -1.0  # -1: the config's initial_soc
    current: float = 0.0
    consumed_mah: float = 0.0

    # the terminal voltage of the last (soc, current) asked (a state message asks it at every
    # output; it changes only when the pack steps)
    _v_key: tuple[float, float] | None = field(default=None, init=False, repr=False, compare=False)
    _v: float = field(default=0.0, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.soc < 0:
            self.soc = float(self.cfg.initial_soc)

    @property
    def voltage(self) -> float:
        key = (self.soc, self.current)
        if key != self._v_key:
            self._v_key, self._v = key, terminal_voltage(self.soc, self.current, self.cfg)
        return self._v

    @property
    def thrust_factor(self) -> float:
        return thrust_factor(self.voltage, self.cfg)

    def step(self, thrusts: Mapping[str, float], dt: float) -> float:
        """Draw the current of ``thrusts`` (N) for ``dt`` (s); returns the new thrust factor."""
        self.current = battery_current(thrusts, self.cfg)
        self.soc = soc_step(self.soc, self.current, dt, self.cfg)
        self.consumed_mah += self.current * float(dt) / AS_PER_MAH
        return self.thrust_factor

    def as_dict(self) -> dict[str, float]:
        """The ``battery`` entry of a boat's state message (``BoatState.battery``)."""
        return {
            "voltage_v": self.voltage,
            "current_a": self.current,
            "soc": self.soc,
            "consumed_mah": self.consumed_mah,
            "remaining_pct": 100.0 * self.soc,
        }
