"""The whole VAM plant as a :class:`~opsynth.simulator.plants.PlantDefinition`: ``vam-plant``.

Registered through pyproject's ``opsynth.plants`` entry points. Everything is read from the
whole plant's own tables: the signal table (``opsynth.simulator.vam.signals``), the 26 loops of
W2 Appendix 2 (``control``), the scenarios and malfunction hooks of ``scenarios`` (helper H's
``scenarios.json``, plus a ``normal`` scenario without malfunctions, ours: the base case to
start from). :meth:`VamPlantDefinition.plant` starts a :class:`~opsynth.simulator.vam.plant.
VamPlant`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

from opsynth.simulator.errors import ScenarioError
from opsynth.simulator.plants import (
    ControllerInfo,
    MalfunctionHook,
    PlantDefinition,
    RunningPlant,
    ScenarioLike,
)
from opsynth.simulator.scenarios import ParamSpec
from opsynth.simulator.signals import Signal
from opsynth.simulator.vam import scenarios as vam_scenarios
from opsynth.simulator.vam.control import default_loop_table
from opsynth.simulator.vam.plant import MODES, PLANT_ID, VamPlant, VamSnapshot
from opsynth.simulator.vam.scenarios import VamMalfunction
from opsynth.simulator.vam.signals import SETTABLE_SIGNALS, SIGNALS_BY_TAG, VAM_SIGNALS

_START = ParamSpec(
    "start_min",
    0.0,
    60.0,
    0.0,
    "min",
    "minutes after the start at which the procedure starts",
)


@dataclass(frozen=True)
class NormalScenario:
    """The base case: no malfunction (ours; the plant at W3's steady state under its loops)."""

    name: str = "normal"
    title: str = "Normal operation (no malfunction)"
    description: str = (
        "The plant at its base case (W2 Appendices 1 and 3) under Luyben's control structure "
        "with Chen's tunings; nothing fails."
    )
    params: tuple[ParamSpec, ...] = (_START,)

    def resolve(self, values: Mapping[str, Any] | None = None) -> dict[str, float]:
        given = dict(values or {})
        unknown = [k for k in given if k != "start_min"]
        if unknown:
            raise ScenarioError(
                f"scenario 'normal' has no parameter {unknown[0]!r}; valid: start_min"
            )
        v = float(given.get("start_min", _START.default))
        if not _START.lo <= v <= _START.hi:
            raise ScenarioError(
                f"scenario 'normal': parameter 'start_min' = {v:g} is outside its range "
                f"{_START.lo:g}..{_START.hi:g} min"
            )
        return {"start_min": v}

    def malfunctions(self, values: Mapping[str, Any] | None = None) -> tuple[Any, ...]:
        self.resolve(values)
        return ()


NORMAL = NormalScenario()


def _controllers() -> tuple[ControllerInfo, ...]:
    table = default_loop_table()
    out = []
    for tag, pv in zip(table.tag, table.pv_tag, strict=True):
        out.append(
            ControllerInfo(
                tag,
                MODES,
                pv if pv is not None else f"{tag}.PV",
                f"{tag}.SV",
                f"{tag}.MV",
            )
        )
    return tuple(out)


@dataclass(frozen=True)
class VamPlantDefinition:
    """The whole VAM plant (Luyben & Tyreus 1998; Chen et al. 2003's model and control)."""

    id: str = PLANT_ID
    title: str = "VAM plant (whole process: Chen et al. 2003 model, Luyben's control)"
    description: str = (
        "The vinyl acetate monomer process of Luyben & Tyreus (1998) as Chen, Dave, McAvoy & "
        "Luyben (2003) model it: vaporizer V130, plug-flow reactor, FEHE, separator, "
        "compressor, absorber, CO2 removal, gas removal, HAc tank and the azeotropic column "
        "with its decanter (246 states, 26 MVs, 43 measurements), under the 26 loops of their "
        "Appendix 2; PC130 holds the gas-loop pressure with the fresh C2H4 valve PCV101."
    )
    default_scenario: str = vam_scenarios.DEFAULT_SCENARIO
    reward_tag: str = "PC130.PV"
    overview_tags: tuple[str, ...] = (
        "PC130.PV",
        "PC130.MV",
        "FI101.PV",
        "LC130.PV",
        "TI130.PV",
        "TC140.PV",
        "AI140.O2",
        "FI211.PV",
    )

    @property
    def signals(self) -> tuple[Signal, ...]:
        return VAM_SIGNALS

    @cached_property
    def scenarios(self) -> Mapping[str, ScenarioLike]:
        out: dict[str, ScenarioLike] = {NORMAL.name: NORMAL}
        out.update(vam_scenarios.scenarios())
        return out

    @property
    def controllers(self) -> tuple[ControllerInfo, ...]:
        return _controllers()

    @property
    def malfunction_hooks(self) -> tuple[MalfunctionHook, ...]:
        return vam_scenarios.malfunction_hooks()

    def signal(self, tag: str) -> Signal:
        sig = SIGNALS_BY_TAG.get(tag)
        if sig is None:
            raise KeyError(f"unknown tag {tag!r}; valid tags: {', '.join(SIGNALS_BY_TAG)}")
        return sig

    def settable(self) -> tuple[Signal, ...]:
        return SETTABLE_SIGNALS

    def scenario(self, name: str) -> ScenarioLike:
        found = self.scenarios.get(name)
        if found is None:
            raise ScenarioError(
                f"unknown scenario {name!r}; valid scenarios: {', '.join(self.scenarios)}"
            )
        return found

    def plant(
        self,
        n: int = 1,
        malfunctions: Sequence[VamMalfunction] | Sequence[Sequence[VamMalfunction]] = (),
    ) -> VamPlant:
        return VamPlant(n, malfunctions)


VAM_PLANT = VamPlantDefinition()


def _conforms(
    definition: VamPlantDefinition, plant: VamPlant
) -> tuple[PlantDefinition, RunningPlant[VamSnapshot]]:
    """Static check (mypy): the whole plant implements the plant protocols."""
    return definition, plant
