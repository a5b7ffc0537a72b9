"""Typed objects to JSON data and back, at the service's edges (database, API, ``--json``).

The planner's, the agent's and the pipeline's frozen dataclasses are serialised here, once,
by pydantic's ``TypeAdapter``; their field names are the JSON names, so nothing is mapped by
hand.
"""

from __future__ import annotations

from typing import Any, TypeVar

from pydantic import TypeAdapter

T = TypeVar("T")


_ADAPTERS: dict[Any, TypeAdapter[Any]] = {}


def adapter(tp: Any) -> TypeAdapter[Any]:
    """The (cached) TypeAdapter of ``tp``; the service's own, so that serialising a plan does
    not import the agent package (gymnasium) as ``opsynth.agent.config.adapter`` would."""
    if tp not in _ADAPTERS:
        _ADAPTERS[tp] = TypeAdapter(tp)
    return _ADAPTERS[tp]


def dump(obj: object, exclude: set[str] | None = None) -> Any:
    """The JSON-safe form of ``obj`` (tuples as lists, enums as values); top-level fields in
    ``exclude`` are left out."""
    return adapter(type(obj)).dump_python(obj, mode="json", exclude=exclude)


def load(tp: type[T], data: object) -> T:
    """``data`` validated into ``tp`` (raises pydantic's ValidationError)."""
    value: T = adapter(tp).validate_python(data)
    return value
