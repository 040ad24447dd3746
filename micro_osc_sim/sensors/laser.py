"""The laser displacement meter, a model of the SONY VL10 (PHYSICS.md §5).

It is fixed in the lab and looks at the beam at x_L; what it sees is y_L = u_y + w(x_L, t).
It reports only d = y_L − y_ref, with y_ref latched when the meter is zeroed. By construction
the only input it ever receives is the sampled y_L, so no gap, absolute position or object
information can reach its output.

Signal chain per sample: first-order low-pass (optional bandwidth) → subtract the zero
reference → seeded Gaussian noise → range check (saturate, STATUS_OUT_OF_RANGE) →
quantisation to the resolution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.signal import lfilter

STATUS_OK = 0
STATUS_OUT_OF_RANGE = 1


@dataclass(frozen=True)
class LaserConfig:
    """sample_rate (Hz); bandwidth (Hz, inf = ideal); resolution (m, 0 = none); noise_std (m);
    seed (noise generator seed); range (m, half of the measurement span around the zero)."""

    sample_rate: float = 1.0e5
    bandwidth: float = math.inf
    resolution: float = 0.0
    noise_std: float = 0.0
    seed: int = 0
    range: float = 5.0e-4


_NO_NOISE = np.zeros(0)


@njit(cache=True)
def _readout(f, y_ref, noise, span, d, status):
    """d = f − y_ref (+ noise when given), status from |d| > span, d clipped to ±span (m).

    One pass for what is otherwise four array operations per sample batch.
    """
    add = noise.shape[0] > 0
    for k in range(f.shape[0]):
        x = f[k] - y_ref
        if add:
            x = x + noise[k]
        status[k] = STATUS_OUT_OF_RANGE if abs(x) > span else STATUS_OK
        if x > span:
            x = span
        elif x < -span:
            x = -span
        d[k] = x


class LaserMeter:
    """Turns sampled absolute beam positions y_L (m) into relative readings d (m) and a status."""

    def __init__(self, cfg: LaserConfig):
        self.cfg = cfg
        self.reset()

    @property
    def sample_period(self) -> float:
        """Time between samples, s."""
        return 1.0 / self.cfg.sample_rate

    def reset(self) -> None:
        """Fresh instrument: unzeroed (zeroed on the first sample), filter empty, noise reseeded."""
        self._rng = np.random.default_rng(self.cfg.seed)
        self._y_ref: float | None = None
        self._filt: float | None = None

    def get_state(self) -> tuple:
        """The meter's mutable state (noise generator, zero reference, filter), a copy."""
        return (self._rng.bit_generator.state, self._y_ref, self._filt)

    def set_state(self, state: tuple) -> None:
        """Restore a ``get_state`` copy: later readings are bit-identical to the original's."""
        rng_state, self._y_ref, self._filt = state
        self._rng = np.random.default_rng(self.cfg.seed)
        self._rng.bit_generator.state = rng_state

    def zero(self, y_l_now: float | None = None) -> None:
        """Latch the zero reference: at the current filtered reading, or at y_l_now (m)."""
        self._y_ref = self._filt if y_l_now is None else float(y_l_now)

    def measure(self, y_l: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Readings d (m) and status (uint8) for consecutive samples y_L (m)."""
        y_l = np.asarray(y_l, dtype=float)
        f = self._filter(y_l)
        if self._y_ref is None:
            self._y_ref = float(f[0]) if len(f) else None
        noise = (self._rng.normal(0.0, self.cfg.noise_std, size=f.shape)
                 if self.cfg.noise_std > 0.0 else _NO_NOISE)
        d = np.empty_like(f)
        status = np.empty(f.shape, np.uint8)
        _readout(f, self._y_ref or 0.0, noise, self.cfg.range, d, status)
        if self.cfg.resolution > 0.0:
            d = np.round(d / self.cfg.resolution) * self.cfg.resolution
        return d, status

    def _filter(self, y: np.ndarray) -> np.ndarray:
        """First-order low-pass, exact for a sample-and-hold input: a = exp(−2π f_c Δt)."""
        if math.isinf(self.cfg.bandwidth) or len(y) == 0:
            if len(y):
                self._filt = float(y[-1])
            return y
        a = math.exp(-2.0 * math.pi * self.cfg.bandwidth * self.sample_period)
        s = float(y[0]) if self._filt is None else self._filt
        out, _ = lfilter([1.0 - a], [1.0, -a], y, zi=[a * s])
        self._filt = float(out[-1])
        return out
