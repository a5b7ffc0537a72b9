"""Qualify a numeric sensor snapshot into observations (up / down / normal).

A reading is normal while ``|value - normal| <= band``; the normal value and band of each tag
come from the knowledge base. ``tolerance`` overrides every band with a fraction of the tag's
instrument span (for example 0.01 = 1 % of span).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

from opsynth.knowledge.model import Direction, KnowledgeBase, Observability
from opsynth.planner.errors import InvalidRequestError


def qualify_reading(value: float, normal: float, band: float) -> Direction:
    """up if ``value`` lies above ``normal + band``, down below ``normal - band``, else normal."""
    if value > normal + band:
        return Direction.UP
    if value < normal - band:
        return Direction.DOWN
    return Direction.NORMAL


def qualify_readings(
    readings: Mapping[str, float],
    kb: KnowledgeBase,
    tolerance: float | None = None,
    *,
    include_hidden: bool = False,
    tags: Iterable[str] | None = None,
) -> dict[str, Direction]:
    """Observations for every reading of a tag the base knows.

    ``readings`` maps tag -> value in the tag's unit (e.g. a simulator snapshot); readings of
    tags the base does not declare are ignored, as are hidden tags unless ``include_hidden``
    (a plant operator cannot see them). ``tags`` restricts the result to those tags. A reading
    that is not a finite number raises ``InvalidRequestError``.
    """
    if tolerance is not None and not (tolerance > 0):
        raise InvalidRequestError(
            "tolerance", str(tolerance), "must be a positive fraction of span"
        )
    wanted = set(tags) if tags is not None else None
    out: dict[str, Direction] = {}
    for tag, raw in readings.items():
        info = kb.tags_by_name.get(tag)
        if info is None or (wanted is not None and tag not in wanted):
            continue
        if info.observability is Observability.HIDDEN and not include_hidden:
            continue
        try:
            value = float(raw)
        except (TypeError, ValueError):
            raise InvalidRequestError("readings", tag, f"{raw!r} is not a number") from None
        if not math.isfinite(value):
            raise InvalidRequestError("readings", tag, f"{raw!r} is not a finite number")
        band = info.band if tolerance is None else tolerance * (info.span[1] - info.span[0])
        out[tag] = qualify_reading(value, info.normal, band)
    return out
