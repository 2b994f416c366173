"""Loop timing: the controller's rate and the dead time between measurement and command.

A digital controller samples its sensors at the instants t_j = j T_c (T_c = 1 / rate),
computes the command and sends it; the element receives it ``delay`` seconds later
(computation and bus, docs/science.md §8) and holds it until the next command arrives. The
held command seen by the element is therefore the controller's zero-order-hold signal
shifted by the delay: u_el(t) = u_j for t in [t_j + τ, t_{j+1} + τ).

The record (and the simulation of the body) runs at the excitation rate f_s, an
integer multiple of the controller rate (``divisor`` = f_s / rate). With the plant
period T = 1 / f_s and τ = m T + δ (m whole samples, 0 ≤ δ < T), the element input
over the plant sample [iT, (i + 1)T] is the held command h_{i−m−1} on [iT, iT + δ]
and h_{i−m} on [iT + δ, (i + 1)T], where h_i is the controller's output held at
plant sample i (h_i = u_⌊i / divisor⌋). The simulation splits the sample at δ and
integrates each part with its own input: the exact discretisation of a delayed hold,
no Padé approximation (:mod:`workbench.closed_loop`). The same split, read at the
controller rate, gives the linearised loop's exact discretisation
(:func:`workbench.stability.delayed_hold`).

The elements' own dead times and lags belong to the elements, not to ``delay``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.errors import InputError

__all__ = ["LoopTiming", "split_delay"]

#: A delay within this fraction of a sample of a whole number of samples is whole.
WHOLE_TOL = 1e-9


def split_delay(delay: float, period: float) -> tuple[int, float]:
    """A delay as whole periods and a remainder: ``delay = m·period + δ``, 0 ≤ δ < period.

    Parameters
    ----------
    delay
        Dead time, s (≥ 0).
    period
        Sample period, s (> 0).

    Returns
    -------
    tuple
        ``(m, δ)``: whole periods and the remainder in s (0.0 when the delay is whole to
        within ``WHOLE_TOL`` of a period).
    """
    ratio = delay / period
    m = math.floor(ratio + WHOLE_TOL)
    frac = ratio - m
    if frac < WHOLE_TOL:
        return m, 0.0
    return m, frac * period


@dataclass(frozen=True)
class LoopTiming:
    """When the controller samples and when its command acts (a design's ``[loop]``).

    Parameters
    ----------
    fs
        Sample rate of the record and the plant simulation, Hz.
    delay
        Dead time between measurement and command, s (≥ 0, any value).
    rate
        The controller's rate, Hz: ``fs`` divided by a whole number (default ``fs``).
    """

    fs: float
    delay: float
    rate: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.fs) and self.fs > 0):
            raise InputError(f"[loop] sample rate {self.fs} Hz must be positive")
        if not (isinstance(self.delay, (int, float)) and math.isfinite(self.delay)):
            raise InputError(f"[loop] delay: {self.delay!r}; expected a number of seconds >= 0")
        if self.delay < 0:
            raise InputError(f"[loop] delay: {self.delay} s is negative; expected >= 0 s")
        rate = self.fs if self.rate is None else self.rate
        if not (math.isfinite(rate) and rate > 0):
            raise InputError(f"[loop] rate: {rate} Hz; expected a positive rate")
        ratio = self.fs / rate
        if ratio < 1 - 1e-12 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise InputError(
                f"[loop] rate: {rate:g} Hz does not divide the sample rate [excitation] fs = "
                f"{self.fs:g} Hz; expected fs / n for a whole n, e.g. {self.fs:g}, "
                f"{self.fs / 2:g} or {self.fs / 5:g} Hz"
            )
        object.__setattr__(self, "rate", float(rate))

    @classmethod
    def default(cls, fs: float, rate: float | None = None) -> LoopTiming:
        """The default timing: one controller sample of delay (computation and bus).

        Parameters
        ----------
        fs
            Sample rate of the plant simulation, Hz.
        rate
            The controller's rate, Hz (default ``fs``).
        """
        r = fs if rate is None else rate
        return cls(fs, 1.0 / r, rate)

    @property
    def divisor(self) -> int:
        """Plant samples per controller sample (f_s / rate)."""
        return int(round(self.fs / self.rate))

    @property
    def period(self) -> float:
        """The controller's period T_c, s."""
        return 1.0 / self.rate

    @property
    def plant_period(self) -> float:
        """The plant's sample period T, s."""
        return 1.0 / self.fs

    @property
    def plant_delay(self) -> tuple[int, float]:
        """The delay in plant samples: ``(m, δ)`` with ``delay = m T + δ``, 0 ≤ δ < T."""
        return split_delay(self.delay, self.plant_period)

    @property
    def buffer_length(self) -> int:
        """Held commands the loop remembers: h_{i−1} … h_{i−L} (plant rate).

        L = m + 1 with a fractional remainder, m without; at least 1 when the controller
        runs slower than the plant (the hold itself remembers the last command).
        """
        m, frac = self.plant_delay
        length = m + (1 if frac > 0 else 0)
        return max(length, 1 if self.divisor > 1 else 0)

    def with_delay(self, delay: float) -> LoopTiming:
        """The same rates with another delay, s.

        Parameters
        ----------
        delay
            Dead time between measurement and command, s.
        """
        return LoopTiming(self.fs, float(delay), self.rate)

    def phases(self, n: int) -> np.ndarray:
        """1.0 at the plant samples where the controller samples (i mod divisor = 0), else 0.

        Parameters
        ----------
        n
            Number of plant samples.
        """
        i = np.arange(int(n))
        return (i % self.divisor == 0).astype(float)

    def describe(self) -> dict[str, float | int]:
        """Plain data (SI units): rate, period, delay and its split in plant samples."""
        m, frac = self.plant_delay
        return {
            "rate_hz": self.rate,
            "period_s": self.period,
            "delay_s": self.delay,
            "delay_samples": self.delay * self.fs,
            "delay_whole_samples": m,
            "delay_fraction_s": frac,
            "divisor": self.divisor,
        }
