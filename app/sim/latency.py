"""The latency line between an image and the command that acts on it (tutorial VII)."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

__all__ = ["LatencyLine"]


class LatencyLine:
    """Delays commands by ``delay`` samples (a whole number plus a fraction).

    :meth:`push` takes the command computed at sample k and returns the commands that act
    during the period ``[kT, (k+1)T)`` as ``(screw, fraction_of_period)`` pieces: with
    ``delay = n + phi`` the command of sample ``k - n - 1`` for the first ``phi`` of the
    period, then that of sample ``k - n``. Before any command arrives the device is at rest.
    """

    def __init__(self, delay: float = 0.0, width: int = 6):
        self.history: deque[np.ndarray] = deque()
        self.rest = np.zeros(width)  # the command before any arrives (a screw: 6 zeros)
        self.set_delay(delay)

    def set_delay(self, delay: float) -> None:
        if not delay >= 0:
            raise ValueError(f"delay must be >= 0 samples, got {delay}")
        self.delay = float(delay)
        self.whole = int(math.floor(self.delay))
        self.fraction = self.delay - self.whole

    def _issued(self, ago: int) -> np.ndarray:
        if ago < len(self.history):
            return self.history[-1 - ago]
        return self.rest

    def push(self, screw: np.ndarray) -> list[tuple[np.ndarray, float]]:
        self.history.append(np.array(screw, dtype=float))
        while len(self.history) > self.whole + 2:
            self.history.popleft()
        if self.fraction == 0.0:
            return [(self._issued(self.whole), 1.0)]
        return [
            (self._issued(self.whole + 1), self.fraction),
            (self._issued(self.whole), 1.0 - self.fraction),
        ]
