"""Malfunction scenarios of the feed section as data, in a registry that lists valid names."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from opsynth.simulator.errors import ScenarioError
from opsynth.simulator.malfunctions import Malfunction, MalfunctionKind


@dataclass(frozen=True)
class ParamSpec:
    """One scenario parameter: its range, default, unit and meaning."""

    name: str
    lo: float
    hi: float
    default: float
    unit: str
    description: str


START = ParamSpec(
    "start_min",
    0.0,
    60.0,
    0.0,
    "min",
    "minutes after onset at which the procedure starts (the plant's PID runs alone until then)",
)


def param_of(scenario: str, params: tuple[ParamSpec, ...], name: str) -> ParamSpec:
    """The parameter ``name`` of a scenario; ScenarioError listing the valid ones."""
    for p in params:
        if p.name == name:
            return p
    raise ScenarioError(
        f"scenario {scenario!r} has no parameter {name!r}; "
        f"valid: {', '.join(p.name for p in params)}"
    )


def resolve_params(
    scenario: str, params: tuple[ParamSpec, ...], values: Mapping[str, Any] | None
) -> dict[str, float]:
    """Every parameter of a scenario with defaults filled in, each checked against its range:
    ScenarioError names the first unknown, non-numeric or out-of-range one. Any plant's
    scenarios resolve their parameters here."""
    given = dict(values or {})
    for name in given:
        param_of(scenario, params, name)
    out: dict[str, float] = {}
    for p in params:
        raw = given.get(p.name, p.default)
        try:
            v = float(raw)
        except (TypeError, ValueError):
            raise ScenarioError(
                f"scenario {scenario!r}: parameter {p.name!r} must be a number, got {raw!r}"
            ) from None
        if not p.lo <= v <= p.hi:
            raise ScenarioError(
                f"scenario {scenario!r}: parameter {p.name!r} = {v:g} is outside its range "
                f"{p.lo:g}..{p.hi:g} {p.unit}"
            )
        out[p.name] = v
    return out


@dataclass(frozen=True)
class Scenario:
    """A named malfunction scenario: parameters with ranges and how they become malfunctions.

    The malfunction begins at t = 0 of the simulation; the procedure (and the reward window)
    begins ``start_min`` later.
    """

    name: str
    title: str
    description: str
    params: tuple[ParamSpec, ...]
    build: Callable[[Mapping[str, float]], tuple[Malfunction, ...]]

    def param(self, name: str) -> ParamSpec:
        return param_of(self.name, self.params, name)

    def resolve(self, values: Mapping[str, Any] | None = None) -> dict[str, float]:
        """All parameters with defaults filled in; raises ScenarioError naming bad ones."""
        return resolve_params(self.name, self.params, values)

    def malfunctions(self, values: Mapping[str, Any] | None = None) -> tuple[Malfunction, ...]:
        return self.build(self.resolve(values))


def _ramp(name: str, default: float = 0.0) -> ParamSpec:
    return ParamSpec(name, 0.0, 30.0, default, "min", "minutes the change takes (0 = step)")


def _start(default: float) -> ParamSpec:
    return ParamSpec(START.name, START.lo, START.hi, default, START.unit, START.description)


def _factor(kind: MalfunctionKind) -> Callable[[Mapping[str, float]], tuple[Malfunction, ...]]:
    def build(v: Mapping[str, float]) -> tuple[Malfunction, ...]:
        return (Malfunction(kind, v["magnitude"], 0.0, v["ramp_min"]),)

    return build


def _stuck(valve: str) -> Callable[[Mapping[str, float]], tuple[Malfunction, ...]]:
    def build(v: Mapping[str, float]) -> tuple[Malfunction, ...]:
        return (Malfunction(MalfunctionKind.VALVE_STUCK, v["position"] / 100.0, element=valve),)

    return build


def _sensor(kind: MalfunctionKind, tag: str, key: str) -> Callable[..., tuple[Malfunction, ...]]:
    def build(v: Mapping[str, float]) -> tuple[Malfunction, ...]:
        return (Malfunction(kind, v[key], element=tag),)

    return build


_SCENARIOS: tuple[Scenario, ...] = (
    Scenario(
        "mal03",
        "MAL03 Change C2H4 feed pressure",
        "The fresh ethylene supply pressure upstream of PCV101 changes to a fraction of normal "
        "(0.933 MPaG); FI101 flow jumps, V130 pressure follows and PC130 corrects slowly.",
        (
            ParamSpec(
                "magnitude",
                0.9,
                1.2,
                1.2,
                "x normal",
                "supply gauge pressure as a fraction of normal",
            ),
            _ramp("ramp_min"),
            _start(0.0),
        ),
        _factor(MalfunctionKind.SUPPLY_PRESSURE),
    ),
    Scenario(
        "pcv101_stuck",
        "PCV101 stuck",
        "PCV101's positioner fails: the fresh C2H4 valve goes to a fixed opening and no longer "
        "follows PC130, so V130 pressure runs away while PC130's output saturates.",
        (ParamSpec("position", 0.0, 100.0, 60.0, "%", "opening the valve sticks at"), _start(5.0)),
        _stuck("PCV101"),
    ),
    Scenario(
        "lcv130_stuck",
        "LCV130 stuck",
        "LCV130's positioner fails: the HAc liquid feed valve goes to a fixed opening and no "
        "longer follows LC130, so the V130 level drifts.",
        (ParamSpec("position", 0.0, 100.0, 35.0, "%", "opening the valve sticks at"), _start(5.0)),
        _stuck("LCV130"),
    ),
    Scenario(
        "fi101_bias",
        "FI101 transmitter bias",
        "The fresh C2H4 flowmeter FI101 reads off by a fixed fraction; the process itself is "
        "undisturbed.",
        (ParamSpec("bias", -0.5, 0.5, 0.3, "fraction", "relative reading error"), _start(5.0)),
        _sensor(MalfunctionKind.SENSOR_BIAS, "FI101.PV", "bias"),
    ),
    Scenario(
        "pc130_drift",
        "PC130 transmitter drift",
        "The V130 pressure transmitter drifts; PC130 holds the drifting reading at its set "
        "value, so the true pressure moves the other way.",
        (
            ParamSpec("rate", -0.003, 0.003, -0.002, "MPa/min", "drift of the reading per minute"),
            _start(5.0),
        ),
        _sensor(MalfunctionKind.SENSOR_DRIFT, "PC130.PV", "rate"),
    ),
    Scenario(
        "hac_pump_loss",
        "HAc feed pump pressure loss",
        "The HAc feed pump's discharge pressure falls, so less liquid passes LCV130 and the "
        "V130 level falls while LC130 opens the valve.",
        (
            ParamSpec(
                "magnitude",
                0.85,
                1.0,
                0.92,
                "x normal",
                "pump discharge gauge pressure as a fraction of normal",
            ),
            _ramp("ramp_min"),
            _start(5.0),
        ),
        _factor(MalfunctionKind.PUMP_PRESSURE),
    ),
    Scenario(
        "steam_loss",
        "Steam supply loss to V130",
        "Less steam reaches the V130 heater: the liquid cools, evaporation falls, the level "
        "rises and LC130 closes LCV130.",
        (
            ParamSpec(
                "magnitude", 0.0, 1.0, 0.7, "x normal", "steam available as a fraction of normal"
            ),
            _ramp("ramp_min"),
            _start(5.0),
        ),
        _factor(MalfunctionKind.STEAM_SUPPLY),
    ),
    Scenario(
        "recycle_gas_change",
        "Recycle gas flow change",
        "The recycle gas flow through V130 changes: more (cooler) carrier gas cools the liquid by "
        "several kelvin, and the level dips while LC130 opens LCV130 a little.",
        (
            ParamSpec(
                "magnitude", 0.8, 1.2, 1.15, "x normal", "recycle gas flow as a fraction of normal"
            ),
            _ramp("ramp_min"),
            _start(5.0),
        ),
        _factor(MalfunctionKind.RECYCLE_GAS),
    ),
    Scenario(
        "c2h4_uptake_change",
        "Reactor C2H4 uptake change",
        "The reactor consumes less (or more) ethylene, e.g. as catalyst activity falls: gas "
        "accumulates in the loop, V130 pressure rises and PC130 cuts the fresh C2H4 flow.",
        (
            ParamSpec(
                "magnitude", 0.8, 1.2, 0.85, "x normal", "C2H4 uptake as a fraction of normal"
            ),
            _ramp("ramp_min"),
            _start(5.0),
        ),
        _factor(MalfunctionKind.C2H4_UPTAKE),
    ),
)

SCENARIOS: Mapping[str, Scenario] = {s.name: s for s in _SCENARIOS}


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``; raises ScenarioError listing the valid names."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ScenarioError(
            f"unknown scenario {name!r}; valid scenarios: {', '.join(SCENARIOS)}"
        ) from None
