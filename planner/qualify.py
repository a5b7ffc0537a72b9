"""Qualify a numeric sensor snapshot into observations (up / down / normal / at a limit).

A reading is normal while ``|value - normal| <= band``; the normal value and band of each tag
come from the knowledge base. ``tolerance`` overrides every band with a fraction of the tag's
instrument span (for example 0.01 = 1 % of span). ``qualify_observations`` also judges
actuator travel: a reading of an actuator's tag (format 2 ``actuators``, or any controller's
output tag, whose travel is its span) within the actuator's tolerance of the end of its travel
is ``at-high-limit`` / ``at-low-limit``, not plain up / down. ``frozen_tags`` reads a history
of snapshots: a measurement that has not changed at all for ``FROZEN_MIN`` plant minutes while
the other measurements moved is frozen (a held analyser, a frozen transmitter).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

from opsynth.knowledge.model import Direction, KnowledgeBase, Observability, Reading
from opsynth.planner.errors import InvalidRequestError

FROZEN_MIN = 10
"""Plant minutes a measurement must stay exactly flat to count as frozen."""


def measurement_tags(kb: KnowledgeBase) -> tuple[str, ...]:
    """The DCS tags that read the plant: not a controller's set value or output, nor the tag
    of a manipulable (those stay flat whenever nobody moves them)."""
    settings = {t for c in kb.controllers for t in (c.sv, c.mv)}
    settings |= {m.tag for m in kb.manipulables if m.tag is not None}
    return tuple(
        t.tag for t in kb.tags if t.observability is Observability.DCS and t.tag not in settings
    )


def frozen_tags(
    history: Sequence[Mapping[str, float]],
    kb: KnowledgeBase,
    *,
    minutes: int = FROZEN_MIN,
    live: Iterable[str] | None = None,
) -> tuple[str, ...]:
    """The measurements frozen at the end of ``history`` (snapshots one plant minute apart,
    oldest first, tag -> value).

    A measurement is frozen when its reading has not changed at all over the last ``minutes``
    snapshots and lies inside its span (a reading pinned at an end of its span is saturated,
    not frozen), while more than half of the other measurements moved in the same window: a
    live measurement follows the running plant's small wander (in a plant, also its noise), a
    held one does not; a plant that is perfectly still shows nothing either way. ``live``:
    only these tags can be frozen (the ones that move in normal operation; a reading that is
    flat in normal operation too tells nothing). Fewer than ``minutes + 1`` snapshots: none.
    """
    if minutes < 1 or len(history) < minutes + 1:
        return ()
    window = history[-(minutes + 1) :]
    allowed = set(live) if live is not None else None
    flat, moving = [], 0
    candidates = [t for t in measurement_tags(kb) if all(t in row for row in window)]
    for tag in candidates:
        values = {float(row[tag]) for row in window}
        if len(values) > 1:
            moving += 1
            continue
        lo, hi = kb.tags_by_name[tag].span
        value = next(iter(values))
        if lo < value < hi and (allowed is None or tag in allowed):
            flat.append(tag)
    return tuple(flat) if flat and moving * 2 > len(candidates) - 1 else ()


def moving_tags(
    history: Sequence[Mapping[str, float]], minutes: int = FROZEN_MIN
) -> frozenset[str]:
    """The tags whose reading changes over the last ``minutes`` snapshots of ``history`` (one
    plant minute apart, oldest first): in the rows of normal operation, the tags
    :func:`frozen_tags` may call frozen (its ``live``)."""
    window = history[-(minutes + 1) :]
    if not window:
        return frozenset()
    return frozenset(tag for tag in window[0] if len({row[tag] for row in window}) > 1)


def qualify_reading(value: float, normal: float, band: float) -> Direction:
    """up if ``value`` lies above ``normal + band``, down below ``normal - band``, else normal."""
    if value > normal + band:
        return Direction.UP
    if value < normal - band:
        return Direction.DOWN
    return Direction.NORMAL


def travel_limits(kb: KnowledgeBase, tag: str) -> tuple[float, float, float] | None:
    """(low, high, tolerance in the tag's unit) of the actuator ``tag`` reads, or None."""
    actuator = kb.actuator_of_tag.get(tag)
    if actuator is not None and actuator.limits is not None:
        lo, hi = actuator.limits
        return lo, hi, actuator.tolerance * (hi - lo)
    if any(c.mv == tag for c in kb.controllers) and tag in kb.tags_by_name:
        lo, hi = kb.tags_by_name[tag].span
        return lo, hi, 0.005 * (hi - lo)
    return None


def qualify_observations(
    readings: Mapping[str, float],
    kb: KnowledgeBase,
    tolerance: float | None = None,
    *,
    include_hidden: bool = False,
    tags: Iterable[str] | None = None,
) -> dict[str, Reading]:
    """As ``qualify_readings``, with actuators at the end of their travel qualified as
    at-high-limit / at-low-limit (arguments and errors the same)."""
    directions = qualify_readings(readings, kb, tolerance, include_hidden=include_hidden, tags=tags)
    out: dict[str, Reading] = {}
    for tag, direction in directions.items():
        reading = Reading(direction.value)
        limits = travel_limits(kb, tag)
        if limits is not None:
            lo, hi, tol = limits
            value = float(readings[tag])
            if value >= hi - tol:
                reading = Reading.AT_HIGH_LIMIT
            elif value <= lo + tol:
                reading = Reading.AT_LOW_LIMIT
        out[tag] = reading
    return out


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
