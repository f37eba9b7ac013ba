"""When to resample: the adaptive threshold of eq. (19)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class AdaptiveThreshold:
    """``K_o = -0.15 E[D] + 0.295``, eq. (19); resample when ``N_eff <= K_o n``.

    Low friction (a flatter, harder-to-find peak) resamples more often.  The gain
    is clipped to ``[0, 1]``.
    """

    slope: float = -3.0 / 20.0
    offset: float = 0.295

    def gain(self, mean_D: float) -> float:
        """``K_o`` for the current estimate of the peak factor ``E[D]`` [-]."""
        return min(max(self.slope * mean_D + self.offset, 0.0), 1.0)
