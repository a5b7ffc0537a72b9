"""PI(D) controllers as a DCS runs them: positional form, fixed scan, anti-windup, MAN/AUTO.

The algorithm follows the "full-position" PI of Chen's public VAM model (research note
S3, §5.2 item 7): ``out = bias + Kc·(e + (1/Ti)·∫e dt)`` with ``e = action·(SV − PV)/span``,
the output clamped to [0, 1]. Time is simulation time (minutes) passed in as ``dt``; the
controller never reads a clock. Every function works on arrays of shape (n,), one entry per
independent plant of a batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class PIParams:
    """Tuning of one PI loop.

    ``span`` is in the PV's internal unit (kPa for pressure, fraction for level); ``kc`` is
    dimensionless (output fraction per fraction of span); ``ti`` in minutes; ``action`` is
    +1 when a PV above SV must lower the output (PC130 and LC130 are both of this kind).
    """

    kc: float
    ti: float
    span: float
    bias: float = 0.5
    action: float = 1.0
    out_lo: float = 0.0
    out_hi: float = 1.0


def pi_scan(
    p: PIParams,
    sv: FloatArray,
    pv: FloatArray,
    integral: FloatArray,
    auto: BoolArray,
    manual_out: FloatArray,
    dt: float,
) -> tuple[FloatArray, FloatArray]:
    """One controller scan of length ``dt`` minutes; returns ``(output, integral)``.

    AUTO: the integral advances by ``e·dt/Ti`` unless the output is saturated and the error
    pushes further into saturation (conditional integration, no windup).
    MAN: the output is the operator's value and the integral tracks it, so switching back to
    AUTO is bumpless.
    """
    e = p.action * (sv - pv) / p.span
    advanced = integral + e * (dt / p.ti)
    unclamped = p.bias + p.kc * (e + advanced)
    windup = ((unclamped > p.out_hi) & (e > 0.0)) | ((unclamped < p.out_lo) & (e < 0.0))
    i_auto = np.where(windup, integral, advanced)
    out_auto = np.minimum(np.maximum(p.bias + p.kc * (e + i_auto), p.out_lo), p.out_hi)
    if auto.all():  # the common case; skips the MAN arithmetic
        return out_auto, i_auto
    i_man = (manual_out - p.bias) / p.kc - e
    out = np.where(auto, out_auto, manual_out)
    return out, np.where(auto, i_auto, i_man)
