"""From a trained policy to a Procedure: timed steps, trajectories, KPIs and a limit check.

The policy is rolled out deterministically on the requested scenario; its per-minute values
become timed steps (a change smaller than the element's tolerance is merged into the next
step, measured from the last value actually emitted). The steps are then replayed open loop,
so the "proposed" trajectory is exactly what an operator following the steps would see. PID
alone and the oracle run beside it on the same start state.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from opsynth.agent.baselines import OracleResult, oracle
from opsynth.agent.episodes import StartStates, warm_up
from opsynth.agent.rollout import BatchPolicy, BatchRollout, run_pid, run_policy, run_values
from opsynth.agent.spec import Element, EnvSpec, Objective
from opsynth.simulator import get_scenario
from opsynth.simulator.signals import FEED_SECTION_SIGNALS, SIGNALS_BY_TAG

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

DEFAULT_TOLERANCE_FRACTION = 0.005  # of an element's range


def _f(x: float) -> float | None:
    """A JSON-safe float (None for NaN / inf)."""
    return float(x) if np.isfinite(x) else None


@dataclass(frozen=True)
class ProcedureStep:
    """At ``t_min`` after the procedure start set ``element`` to ``value`` (a change of
    ``change`` from the value in force before), in ``unit``."""

    t_min: int
    element: str
    value: float
    change: float
    unit: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "t_min": self.t_min,
            "element": self.element,
            "value": round(self.value, 6),
            "change": round(self.change, 6),
            "unit": self.unit,
        }


@dataclass(frozen=True)
class Trajectory:
    """One run minute by minute: every sensor (t = 0..T), the element values in force during
    each minute (T entries; empty for PID alone) and the reward per step."""

    label: str
    t_min: tuple[float, ...]
    signals: Mapping[str, tuple[float, ...]]
    values: Mapping[str, tuple[float, ...]]
    reward: tuple[float, ...]
    tripped: bool
    trip_min: int | None

    @classmethod
    def from_rollout(
        cls, label: str, r: BatchRollout, elements: Sequence[Element], row: int = 0
    ) -> Trajectory:
        values: dict[str, tuple[float, ...]] = {}
        if r.values is not None:
            values = {e.tag: tuple(map(float, r.values[row, :, j])) for j, e in enumerate(elements)}
        return cls(
            label,
            tuple(map(float, r.t_min)),
            {tag: tuple(map(float, s[row])) for tag, s in r.signals.items()},
            values,
            tuple(map(float, r.reward[row])),
            bool(r.tripped[row]),
            int(r.trip_step[row]) if r.tripped[row] else None,
        )

    @property
    def total_reward(self) -> float:
        return float(sum(self.reward))

    def to_dict(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "t_min": list(self.t_min),
            "signals": {k: [_f(v) for v in s] for k, s in self.signals.items()},
            "values": {k: list(v) for k, v in self.values.items()},
            "reward": {"per_step": list(self.reward), "total": self.total_reward},
            "tripped": self.tripped,
            "trip_min": self.trip_min,
        }


@dataclass(frozen=True)
class Kpis:
    """Figures of one run on the objective's target.

    ``reward`` cumulative objective reward; ``iae`` Σ|s − σ|·1 min over the T minutes (unit ·
    min); ``peak_deviation`` max |s − σ|; ``settle_min`` first minute after which |s − σ| stays
    below the objective's ``settle_band`` to the end (None if it never does);
    ``limit_margin`` the smallest margin to any alarm or trip limit of the signal table over
    the run, as a fraction of the normal-to-limit distance (1 at normal, 0 at the limit,
    negative beyond), with the tag and limit where it occurs.
    """

    reward: float
    iae: float
    peak_deviation: float
    settle_min: int | None
    limit_margin: float
    limit_margin_tag: str
    limit_margin_kind: str
    tripped: bool

    def to_dict(self) -> dict[str, Any]:
        return {
            "reward": self.reward,
            "iae": self.iae,
            "peak_deviation": self.peak_deviation,
            "settle_min": self.settle_min,
            "limit_margin": _f(self.limit_margin),
            "limit_margin_tag": self.limit_margin_tag,
            "limit_margin_kind": self.limit_margin_kind,
            "tripped": self.tripped,
        }


@dataclass(frozen=True)
class LimitViolation:
    """A run crossed a limit: first minute, worst value."""

    run: str
    tag: str
    kind: str  # alarm_lo | alarm_hi | trip_lo | trip_hi
    limit: float
    t_min: float
    worst: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "run": self.run,
            "tag": self.tag,
            "kind": self.kind,
            "limit": self.limit,
            "t_min": self.t_min,
            "worst": self.worst,
        }


@dataclass(frozen=True)
class LimitCheck:
    """Every alarm or trip limit crossed, per run; ``ok`` is about the proposed procedure."""

    ok: bool
    violations: tuple[LimitViolation, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"ok": self.ok, "violations": [v.to_dict() for v in self.violations]}


def _limits(tag: str) -> list[tuple[str, float]]:
    sig = SIGNALS_BY_TAG[tag]
    out = []
    for kind in ("alarm_lo", "alarm_hi", "trip_lo", "trip_hi"):
        limit = getattr(sig, kind)
        if limit is not None:
            out.append((kind, float(limit)))
    return out


LIMITED_TAGS: tuple[str, ...] = tuple(s.tag for s in FEED_SECTION_SIGNALS if _limits(s.tag))


def compute_kpis(objective: Objective, traj: Trajectory) -> Kpis:
    """The KPIs of one trajectory (see :class:`Kpis`)."""
    e = np.abs(np.asarray(traj.signals[objective.target]) - objective.normal)
    outside = np.flatnonzero(e >= objective.settle_band)
    if len(outside) == 0:
        settle: int | None = 0
    elif outside[-1] == len(e) - 1:
        settle = None
    else:
        settle = int(traj.t_min[outside[-1] + 1])
    margin, where, which = np.inf, "", ""
    for tag in LIMITED_TAGS:
        if tag not in traj.signals:
            continue
        v = np.asarray(traj.signals[tag])
        normal = SIGNALS_BY_TAG[tag].normal
        for kind, limit in _limits(tag):
            if limit == normal:
                continue
            m = float(np.min((limit - v) / (limit - normal)))
            if m < margin:
                margin, where, which = m, tag, kind
    return Kpis(
        reward=traj.total_reward,
        iae=float(e[1:].sum()),
        peak_deviation=float(e.max()),
        settle_min=settle,
        limit_margin=float(margin),
        limit_margin_tag=where,
        limit_margin_kind=which,
        tripped=traj.tripped,
    )


def check_limits(trajectories: Mapping[str, Trajectory]) -> LimitCheck:
    """Every alarm/trip limit crossed in each run (first minute and worst value)."""
    found: list[LimitViolation] = []
    for run, traj in trajectories.items():
        for tag in LIMITED_TAGS:
            if tag not in traj.signals:
                continue
            v = np.asarray(traj.signals[tag])
            for kind, limit in _limits(tag):
                bad = v > limit if kind.endswith("_hi") else v < limit
                if bad.any():
                    worst = float(v.max() if kind.endswith("_hi") else v.min())
                    t = traj.t_min[int(np.flatnonzero(bad)[0])]
                    found.append(LimitViolation(run, tag, kind, limit, t, worst))
    ok = not any(v.run == "proposed" for v in found)
    return LimitCheck(ok, tuple(found))


def extract_steps(
    values: FloatArray,
    initial: FloatArray,
    elements: Sequence[Element],
    tolerance: Mapping[str, float],
) -> tuple[tuple[ProcedureStep, ...], FloatArray]:
    """Timed steps from per-minute values (T, k), and the values in force under them.

    A step is emitted at minute t for element j when its value differs from the last emitted
    one (or the initial value) by at least ``tolerance[tag]``; smaller changes are merged
    into a later step.
    """
    T = values.shape[0]
    last = np.asarray(initial, dtype=float).copy()
    in_force = np.empty_like(values)
    steps: list[ProcedureStep] = []
    for t in range(T):
        for j, e in enumerate(elements):
            change = values[t, j] - last[j]
            if abs(change) >= tolerance[e.tag]:
                steps.append(ProcedureStep(t, e.tag, float(values[t, j]), float(change), e.unit))
                last[j] = values[t, j]
        in_force[t] = last
    return tuple(steps), in_force


@dataclass(frozen=True)
class Procedure:
    """The synthesized procedure for one scenario, with its evidence."""

    scenario: str
    params: Mapping[str, float]
    elements: tuple[Element, ...]
    objective: Objective
    steps: tuple[ProcedureStep, ...]
    tolerance: Mapping[str, float]
    trajectories: Mapping[str, Trajectory]
    kpis: Mapping[str, Kpis]
    limit_check: LimitCheck
    policy_reward: float  # the closed-loop policy before merging small changes

    def to_dict(self) -> dict[str, Any]:
        return {
            "scenario": {"name": self.scenario, "params": dict(self.params)},
            "elements": [e.to_dict() for e in self.elements],
            "objective": self.objective.to_dict(),
            "steps": [s.to_dict() for s in self.steps],
            "tolerance": dict(self.tolerance),
            "trajectories": {k: t.to_dict() for k, t in self.trajectories.items()},
            "kpis": {k: v.to_dict() for k, v in self.kpis.items()},
            "limit_check": self.limit_check.to_dict(),
            "policy_reward": self.policy_reward,
        }


def default_tolerance(elements: Sequence[Element]) -> dict[str, float]:
    """Half a percent of each element's range."""
    return {e.tag: DEFAULT_TOLERANCE_FRACTION * (e.hi - e.lo) for e in elements}


def synthesize_procedure(
    spec: EnvSpec,
    params: Mapping[str, Any] | None,
    policy: BatchPolicy,
    oracle_result: OracleResult | None = None,
    tolerance: Mapping[str, float] | None = None,
    oracle_iterations: int = 40,
) -> Procedure:
    """Roll ``policy`` out on scenario ``params`` and build the :class:`Procedure`.

    ``oracle_result`` (computed for the same spec and parameters) is reused if given.
    """
    values = get_scenario(spec.scenario.name).resolve(params)
    starts: StartStates = warm_up(spec.scenario.name, [values])
    tol = {**default_tolerance(spec.elements), **(tolerance or {})}
    closed = run_policy(spec, starts, policy)
    assert closed.values is not None
    initial = np.array([closed.signals[e.tag][0, 0] for e in spec.elements])
    steps, in_force = extract_steps(closed.values[0], initial, spec.elements, tol)
    proposed = run_values(spec, starts, in_force[None])
    pid = run_pid(spec, starts)
    orc = oracle_result or oracle(spec, starts, max_iter=oracle_iterations)
    trajectories = {
        "proposed": Trajectory.from_rollout("proposed", proposed, spec.elements),
        "pid": Trajectory.from_rollout("pid", pid, spec.elements),
        "oracle": Trajectory.from_rollout("oracle", orc.rollout, spec.elements),
    }
    kpis = {k: compute_kpis(spec.objective, t) for k, t in trajectories.items()}
    logger.info(
        "procedure for %s %s: %d steps, reward %.3f (PID %.3f, oracle %.3f)",
        spec.scenario.name,
        values,
        len(steps),
        kpis["proposed"].reward,
        kpis["pid"].reward,
        kpis["oracle"].reward,
    )
    return Procedure(
        scenario=spec.scenario.name,
        params=values,
        elements=spec.elements,
        objective=spec.objective,
        steps=steps,
        tolerance=tol,
        trajectories=trajectories,
        kpis=kpis,
        limit_check=check_limits(trajectories),
        policy_reward=float(closed.total_reward[0]),
    )
