"""The agent's frozen dataclasses as JSON data (run configs, env kwargs), through pydantic.

One generic pair instead of a ``to_dict``/``from_dict`` per class: :func:`dump` gives the
JSON-safe form of any of them, :func:`load` validates data back into the class and raises
:class:`~opsynth.agent.errors.SpecError` naming the field. pydantic stays behind these two
functions; no agent signature takes or returns a pydantic type.
"""

from __future__ import annotations

from typing import Annotated, Any, TypeVar

from pydantic import Field, TypeAdapter, ValidationError

from opsynth.agent.errors import SpecError
from opsynth.simulator.plants import DEFAULT_PLANT

T = TypeVar("T")


def _is_default_plant(plant: object) -> bool:
    return plant == DEFAULT_PLANT


# The id of the plant a spec is for (``opsynth.simulator.plants``). Left out of the JSON form
# when it is the default plant, so a feed-section spec reads (and keys stored policies) as it
# did before plants had ids; loading fills the default back in.
PlantId = Annotated[str, Field(exclude_if=_is_default_plant)]

_ADAPTERS: dict[Any, TypeAdapter[Any]] = {}


def adapter(tp: Any) -> TypeAdapter[Any]:
    """The (cached) TypeAdapter of ``tp``."""
    if tp not in _ADAPTERS:
        _ADAPTERS[tp] = TypeAdapter(tp)
    return _ADAPTERS[tp]


def dump(obj: object) -> Any:
    """The JSON-safe form of a dataclass (tuples as lists, enums as values)."""
    return adapter(type(obj)).dump_python(obj, mode="json")


def load(tp: type[T], data: object, where: str | None = None) -> T:
    """``data`` validated into ``tp``; a SpecError names the first bad field and why."""
    try:
        value: T = adapter(tp).validate_python(data)
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        loc = ".".join(str(p) for p in first["loc"])
        ctx = first.get("ctx") or {}
        value_error = first["type"] == "value_error" and "error" in ctx
        msg = str(ctx["error"]) if value_error else first["msg"]
        more = exc.error_count() - 1
        raise SpecError(
            f"{where or tp.__name__}:{f' field {loc!r}' if loc else ''} {msg}"
            + (f" (and {more} more)" if more else "")
        ) from None
    return value
