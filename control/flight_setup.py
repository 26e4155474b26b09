"""Which of the lab's loops flies, with which controller: ``FlightSetup`` (and the offboard
loop's radio ``Link``), by name (``loop:controller``). Light on purpose (no simulator, no
compiled kernels): the command line builds its options from these names before it
computes anything; ``control.loops`` flies them."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from quadlab.control.errors import ControlError
from quadlab.control.firmware import FIRMWARE_CONTROLLERS, FIRMWARE_RATE, UNCAPPED_COLLECTIVE

LOOPS = ("direct", "offboard", "onboard")
"""The lab's loops (``control.loops``' docstring says what each is)."""
GROUND_CONTROLLERS = ("report", "rotorpy")
"""quadlab's controllers: the report's SE(3) controller and RotorPy's SE3Control law."""


@dataclass(frozen=True)
class Link:
    """The radio link of the offboard loop.

    Attributes:
        rate: Hz at which the ground controller runs and sends a setpoint (<= 1000).
        latency: s from the ground controller's measurement to the setpoint's arrival
            (rounded to firmware ticks, 1 ms).
        drop_rate: probability that a packet is lost (the firmware keeps the last one).
        seed: seed of the drops.
    """

    rate: float = 100.0
    latency: float = 0.0
    drop_rate: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.rate) and 0 < self.rate <= FIRMWARE_RATE):
            raise ControlError(f"link rate must be in (0, {FIRMWARE_RATE:g}] Hz, got {self.rate}")
        if not (np.isfinite(self.latency) and 0 <= self.latency <= 1.0):
            raise ControlError(f"link latency must be in [0, 1] s, got {self.latency}")
        if not (np.isfinite(self.drop_rate) and 0 <= self.drop_rate < 1):
            raise ControlError(f"link drop_rate must be in [0, 1), got {self.drop_rate}")


@dataclass(frozen=True)
class FlightSetup:
    """Which loop flies, with which controller (see the module docstring).

    Attributes:
        loop: one of LOOPS.
        controller: ``direct``/``offboard``: one of GROUND_CONTROLLERS; ``onboard``: one of
            FIRMWARE_CONTROLLERS.
        firmware_controller: ``offboard`` only: the firmware's attitude controller.
        link: ``offboard`` only: the radio link.
    """

    loop: str = "direct"
    controller: str = "report"
    firmware_controller: str = "mellinger"
    link: Link = field(default_factory=Link)

    def __post_init__(self) -> None:
        if self.loop not in LOOPS:
            raise ControlError(f"unknown loop {self.loop!r} (expected one of {LOOPS})")
        allowed = FIRMWARE_CONTROLLERS if self.loop == "onboard" else GROUND_CONTROLLERS
        if self.controller not in allowed:
            raise ControlError(
                f"controller {self.controller!r} cannot fly the {self.loop} loop (expected one "
                f"of {allowed})"
            )
        if self.firmware_controller not in FIRMWARE_CONTROLLERS:
            raise ControlError(
                f"unknown firmware controller {self.firmware_controller!r} (expected one of "
                f"{FIRMWARE_CONTROLLERS})"
            )

    @classmethod
    def parse(cls, name: str, link: Link | None = None) -> FlightSetup:
        """From ``loop:controller`` (e.g. ``onboard:mellinger``, ``offboard:report``) or a
        bare controller name (``report``, ``rotorpy``: direct; a firmware controller:
        onboard)."""
        loop, sep, ctrl = name.partition(":")
        if not sep:
            loop, ctrl = ("onboard" if name in FIRMWARE_CONTROLLERS else "direct"), name
        return cls(loop, ctrl, link=link or Link())

    @property
    def name(self) -> str:
        """``loop:controller``."""
        return f"{self.loop}:{self.controller}"

    @property
    def collective_capped(self) -> bool:
        """Whether the firmware's collective thrust command stops at 65535 per motor in this
        loop (an offboard attitude setpoint, onboard PID or Brescianini), rather than at
        the motors' full duty (onboard Mellinger or Lee: ``firmware.UNCAPPED_COLLECTIVE``)."""
        return not (self.loop == "onboard" and self.controller in UNCAPPED_COLLECTIVE)

    @property
    def uses_firmware(self) -> bool:
        """Whether the loop runs the firmware's code (needs cffirmware)."""
        return self.loop != "direct"

    def describe(self) -> dict[str, Any]:
        """JSON-ready settings."""
        out: dict[str, Any] = {"loop": self.loop, "controller": self.controller}
        if self.loop == "offboard":
            out["firmware_controller"] = self.firmware_controller
            out["link"] = {
                "rate": self.link.rate,
                "latency": self.link.latency,
                "drop_rate": self.link.drop_rate,
            }
        return out
