"""The process stream passed between unit functions of the whole-plant model.

Pressure is not part of a stream: it is passed separately where it matters (the gas loop, the
column), as W3 (``ccode/VAModel.c``) does.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class Stream(NamedTuple):
    """A batch of n material streams in W3's units and component order (O2 .. HAc)."""

    F: FloatArray
    """(n,) molar flow, kmol/min."""
    x: FloatArray
    """(n, 7) mole fractions, order O2, CO2, C2H4, C2H6, VAc, H2O, HAc."""
    T: FloatArray
    """(n,) temperature, degC."""


def zero_stream(n: int) -> Stream:
    """A batch of n empty streams (F = 0, x = 0, T = 0), e.g. a feed that is switched off."""
    return Stream(np.zeros(n), np.zeros((n, 7)), np.zeros(n))
