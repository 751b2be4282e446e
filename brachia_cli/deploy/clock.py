"""The deploy loop's clock: real time on the robot, lock-step simulated time on the HIL.

The loop, the motor bus and the IMU check read time only through a clock, and wait only
through it:

* :class:`RealClock` is ``time.monotonic()`` and ``time.sleep``: the robot, and the HIL's
  real-time mode (the soak benchmark).
* :class:`SimClock` is simulated time that moves only when the loop waits. Every
  simulated device on the bus (the HIL's motors, an external fault injector) is attached
  to it; waiting runs them, event by event, up to the time waited for. A reply window,
  a 5 ms cycle or an IMU timeout therefore lasts exactly as long in simulated time on an
  idle machine as on one whose every core is busy: the timing rules fire on injected
  faults, never on the machine's load. Nothing here runs a thread.
"""

from __future__ import annotations

import math
import time
from typing import Protocol


class SimDevice(Protocol):
    """Something on the simulated bus that acts at simulated times."""

    def poll(self, now: float) -> None:
        """Read what has arrived, do everything due at or before ``now``."""

    def next_event(self) -> float:
        """The simulated time of its next action after the last ``poll`` (inf: none)."""


class RealClock:
    """Wall-clock time (``time.monotonic``)."""

    lockstep = False
    poll_s = 0.0002  # s, how long one wait for a frame lasts

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, t: float) -> None:
        remaining = t - time.monotonic()
        if remaining > 0:
            time.sleep(remaining)

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            time.sleep(seconds)

    def wait(self, deadline: float) -> None:
        """Wait a little for frames to arrive, never past ``deadline``."""
        self.sleep_until(min(deadline, time.monotonic() + self.poll_s))


class SimClock:
    """Simulated time, advanced only by waiting; runs the attached devices."""

    lockstep = True

    def __init__(self, start: float = 0.0):
        self._t = float(start)
        self.devices: list[SimDevice] = []

    def attach(self, device: SimDevice) -> None:
        self.devices.append(device)

    def detach(self, device: SimDevice) -> None:
        if device in self.devices:
            self.devices.remove(device)

    def now(self) -> float:
        return self._t

    def _poll(self) -> None:
        for device in list(self.devices):
            device.poll(self._t)

    def _next_event(self) -> float:
        return min((d.next_event() for d in self.devices), default=math.inf)

    def wait(self, deadline: float) -> None:
        """Run the devices to their next event, or to ``deadline`` if that comes first."""
        self._poll()
        target = min(deadline, self._next_event())
        if target > self._t:
            self._t = target
        elif deadline > self._t:  # a device asks for "now" again: let time move on
            self._t = min(deadline, self._t + 1e-6)
        self._poll()

    def sleep_until(self, t: float) -> None:
        self._poll()
        while self._t < t:
            self.wait(t)

    def sleep(self, seconds: float) -> None:
        self.sleep_until(self._t + max(0.0, seconds))
