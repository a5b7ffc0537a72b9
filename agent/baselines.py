"""Baselines beside every result: the plant's PID alone, and an open-loop oracle.

The oracle knows the scenario exactly and optimises the sequence of per-minute element values
directly on the simulator, under the same cadence, ranges and rate limits as the agent: the
ceiling any open-loop procedure can reach. It is deterministic.

Decision variables are the per-minute changes scaled by the rate limit, u ∈ [-1, 1]^(T·k)
(value_t = value_{t−1} + u_t·max_step, clipped to the range), so L-BFGS-B's box bounds are
exactly the rate limits. Two stages: a robust (soft-L1) least-squares fit of the tracking
residuals a·(s_t − σ) by trust-region Gauss-Newton steps, then L-BFGS-B on the reward with
``max(0, ·)`` as a narrow softplus and |e| softened; the best sequence seen under the true
reward is kept. ``max_iter`` bounds each stage.

Cost: gradients are forward differences, and every problem's base sequence and its T·k
perturbations run side by side as ONE batched plant call. Each (scenario, warm start) pair is
its own L-BFGS-B problem, run in its own thread; the threads meet at a barrier and their
requests are simulated together, so a gradient step for all problems costs about one batch
simulation of T minutes. Two warm starts per scenario: PID alone (hold the values) and a
proportional set-value rule on the objective's loop.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import pickle
import tempfile
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares, minimize

from opsynth.agent.config import dump
from opsynth.agent.episodes import EpisodeBatch, StartStates
from opsynth.agent.rollout import BatchRollout, run_pid, run_values
from opsynth.agent.spec import EnvSpec
from opsynth.simulator.plants import PlantDefinition

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


def pid_baseline(
    spec: EnvSpec, starts: StartStates, plant: PlantDefinition | None = None
) -> BatchRollout:
    """PID alone with set points held at normal, on every start state."""
    return run_pid(spec, starts, plant)


@dataclass(frozen=True)
class OracleResult:
    """Optimised open-loop values per scenario and their rollout under the true reward."""

    values: FloatArray  # (m, T, k)
    rollout: BatchRollout
    evaluations: int  # batched simulations used
    iterations: int  # L-BFGS-B iterations, summed over problems
    cached: bool = False  # the values came from an OracleCache (then no optimisation ran)

    @property
    def total_reward(self) -> FloatArray:
        return self.rollout.total_reward


class _Lockstep:
    """Batches the evaluation requests of several optimiser threads into one call.

    Each thread calls :meth:`request` with its decision vector and blocks; when every
    still-running thread has a request pending, the batch is evaluated once (by the last
    thread to arrive) in the order of the problem ids, so results never depend on timing.
    """

    def __init__(
        self, n: int, evaluate: Callable[[list[int], FloatArray], list[_Evaluation]]
    ) -> None:
        self._evaluate = evaluate
        self._active = n
        self._pending: dict[int, FloatArray] = {}
        self._results: dict[int, _Evaluation] = {}
        self._cond = threading.Condition()
        self._error: BaseException | None = None
        self.calls = 0

    def _run_if_ready(self) -> None:
        if self._pending and len(self._pending) == self._active:
            ids = sorted(self._pending)
            try:
                out = self._evaluate(ids, np.stack([self._pending[i] for i in ids]))
            except BaseException as exc:  # handed to every waiting thread
                self._error = exc
                out = []
            self.calls += 1
            self._pending.clear()
            self._results.update(zip(ids, out, strict=False))
            self._cond.notify_all()

    def request(self, pid: int, u: FloatArray) -> _Evaluation:
        with self._cond:
            if self._error is not None:
                raise self._error
            self._pending[pid] = u
            self._run_if_ready()
            while pid not in self._results and self._error is None:
                self._cond.wait()
            if self._error is not None:
                raise self._error
            return self._results.pop(pid)

    def finish(self) -> None:
        with self._cond:
            self._active -= 1
            self._run_if_ready()


@dataclass(frozen=True)
class _Evaluation:
    """One problem at one point: negated surrogate and gradient (for minimisation), and the
    scaled tracking residuals a·(s_t − σ) with their Jacobian (T, T·k)."""

    u: FloatArray
    f: float
    grad: FloatArray
    residual: FloatArray
    jacobian: FloatArray


class _Problems:
    """The open-loop problems: problem p optimises scenario ``scenario[p]``."""

    def __init__(
        self,
        spec: EnvSpec,
        starts: StartStates,
        plant: PlantDefinition | None,
        fd_step: float,
    ) -> None:
        self.spec, self.starts, self.plant = spec, starts, plant
        self.m, self.T, self.k = starts.m, spec.episode_minutes, len(spec.elements)
        self.dim = self.T * self.k
        self.h = fd_step
        self.lo = np.array([e.lo for e in spec.elements])
        self.hi = np.array([e.hi for e in spec.elements])
        self.step = np.array([e.max_step for e in spec.elements])
        self.pid = run_pid(spec, starts, plant)
        self.v0 = np.stack([self.pid.signals[e.tag][:, 0] for e in spec.elements], axis=1)
        self.eps = 1e-4  # |e| softening, target unit
        self.width: list[float | None] = []  # per problem: softplus width, None = no max(0, ·)
        self.scenario: list[int] = []
        self.best_u: list[FloatArray] = []
        self.best_true: list[float] = []

    def add(self, scenario: int, u0: FloatArray) -> int:
        self.scenario.append(scenario)
        self.best_u.append(u0.copy())
        self.best_true.append(-np.inf)
        self.width.append(None)
        return len(self.scenario) - 1

    def values(self, u: FloatArray, scenario: NDArray[np.int64]) -> FloatArray:
        """Values (rows, T, k) from scaled changes u (rows, T·k) of the given scenarios."""
        du = u.reshape(len(u), self.T, self.k) * self.step
        v = np.empty_like(du)
        prev = self.v0[scenario]
        for t in range(self.T):
            prev = np.clip(prev + du[:, t], self.lo, self.hi)
            v[:, t] = prev
        return v

    def surrogate(self, rollout: BatchRollout, width: FloatArray) -> FloatArray:
        """Smooth objective per row: per minute 1 − a·sqrt(e² + ε²) softly floored at 0 by a
        softplus of ``width`` (rows with width NaN: not floored, so far-off minutes still
        have a gradient), alarm and trip terms as in the objective, nothing after a trip."""
        obj = self.spec.objective
        e = rollout.signals[obj.target][:, 1:] - obj.normal
        x = 1.0 - obj.scale * np.sqrt(e * e + self.eps * self.eps)
        w = np.where(np.isnan(width), 1.0, width)[:, None]
        r = np.where(np.isnan(width)[:, None], x, w * np.logaddexp(0.0, x / w))
        if obj.alarm_weight > 0:
            deg = np.stack(
                [
                    obj.alarm_approach({t: s[:, j] for t, s in rollout.signals.items()})
                    for j in range(1, self.T + 1)
                ],
                axis=1,
            )
            r = r - obj.alarm_weight * deg
        minute = np.arange(1, self.T + 1)
        tripped = rollout.trip_step[:, None] > 0
        keep = ~tripped | (minute <= rollout.trip_step[:, None])
        return np.asarray((r * keep).sum(axis=1) - obj.trip_penalty * rollout.tripped)

    def evaluate(self, ids: list[int], u: FloatArray) -> list[_Evaluation]:
        """Surrogate, residuals and their forward differences for each problem in ``ids``."""
        n1 = self.dim + 1
        u = np.clip(u, -1.0, 1.0)
        sign = np.where(u + self.h > 1.0, -1.0, 1.0)
        pert = np.repeat(u[:, None, :], n1, axis=1)
        eye = np.arange(self.dim)
        pert[:, 1 + eye, eye] += self.h * sign
        scen = np.repeat(np.array([self.scenario[i] for i in ids]), n1)
        rows = pert.reshape(len(ids) * n1, self.dim)
        rollout = run_values(self.spec, self.starts.take(scen), self.values(rows, scen), self.plant)
        width = np.repeat([np.nan if self.width[i] is None else self.width[i] for i in ids], n1)
        f = self.surrogate(rollout, width).reshape(len(ids), n1)
        obj = self.spec.objective
        res = (rollout.signals[obj.target][:, 1:] - obj.normal) * obj.scale
        res = res.reshape(len(ids), n1, self.T)
        true = rollout.total_reward.reshape(len(ids), n1)[:, 0]
        out = []
        for j, p in enumerate(ids):
            if true[j] > self.best_true[p]:
                self.best_true[p] = float(true[j])
                self.best_u[p] = u[j].copy()
            d = self.h * sign[j]
            out.append(
                _Evaluation(
                    u[j].copy(),
                    -float(f[j, 0]),
                    -(f[j, 1:] - f[j, 0]) / d,
                    res[j, 0].copy(),
                    ((res[j, 1:] - res[j, 0]) / d[:, None]).T.copy(),
                )
            )
        return out

    def rule_start(self, gain: float = 20.0) -> FloatArray:
        """Changes u (m, T·k) of ``SV = σ − gain·(s − σ)`` on the first element when it is the
        set value of the objective's loop (zeros otherwise)."""
        obj = self.spec.objective
        u = np.zeros((self.m, self.dim))
        if self.spec.elements[0].tag != f"{obj.target.split('.')[0]}.SV":
            return u
        batch = EpisodeBatch(self.spec, self.plant)
        batch.begin(self.starts)
        values = np.empty((self.m, self.T, self.k))
        for t in range(self.T):
            target = batch.values.copy()
            target[:, 0] = obj.normal - gain * (batch.readings[obj.target] - obj.normal)
            values[:, t] = batch.set_values(target)
            batch.advance()
        prev = np.concatenate([self.v0[:, None, :], values[:, :-1]], axis=1)
        return np.clip(((values - prev) / self.step).reshape(self.m, self.dim), -1.0, 1.0)


class OracleCache:
    """The oracle's optimised values on disk, one small ``.npy`` file per exact problem.

    The key is a SHA-256 of everything the optimisation depends on: the spec (elements,
    objective, cadence), the start states themselves (pickled: the plant's state, inputs and
    malfunctions, so a change of the simulator's numerics is a new key), ``max_iter``,
    ``fd_step`` and the opsynth version. A hit replays the stored values on the current
    simulator, so the KPIs beside a procedure are always those of this code; only the search
    is skipped. Writes are atomic (a temporary file renamed), so concurrent workers sharing
    the folder never read half a file; the oldest files beyond ``keep`` are removed.
    """

    def __init__(self, root: Path | str, keep: int = 1000) -> None:
        self.root = Path(root)
        self.keep = keep

    @staticmethod
    def key(spec: EnvSpec, starts: StartStates, max_iter: int, fd_step: float) -> str:
        from opsynth import __version__

        h = hashlib.sha256()
        meta = {"v": __version__, "spec": dump(spec), "max_iter": max_iter, "fd": fd_step}
        h.update(json.dumps(meta, sort_keys=True).encode())
        h.update(pickle.dumps(starts, protocol=5))
        return h.hexdigest()

    def path(self, key: str) -> Path:
        return self.root / f"{key}.npy"

    def get(self, key: str, shape: tuple[int, ...]) -> FloatArray | None:
        """The stored values of ``key`` if present, readable and of ``shape``, else None."""
        try:
            values = np.load(self.path(key), allow_pickle=False)
        except (OSError, ValueError) as exc:
            if not isinstance(exc, FileNotFoundError):
                logger.warning("oracle cache: %s unreadable (%s); recomputing", key[:12], exc)
            return None
        if values.shape != shape or values.dtype != np.float64:
            return None
        return np.asarray(values, dtype=np.float64)

    def put(self, key: str, values: FloatArray) -> None:
        """Store ``values`` under ``key`` (best effort: a full disk only loses the cache)."""
        tmp: str | None = None
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=self.root, suffix=".tmp")
            with os.fdopen(fd, "wb") as f:
                np.save(f, np.asarray(values, dtype=np.float64), allow_pickle=False)
            os.replace(tmp, self.path(key))
            tmp = None
            self._prune()
        except OSError as exc:
            logger.warning("oracle cache: could not store %s (%s)", key[:12], exc)
        finally:
            if tmp is not None:
                Path(tmp).unlink(missing_ok=True)

    def _prune(self) -> None:
        files = sorted(self.root.glob("*.npy"), key=lambda f: f.stat().st_mtime, reverse=True)
        for stale in files[self.keep :]:
            stale.unlink(missing_ok=True)


def oracle(
    spec: EnvSpec,
    starts: StartStates,
    plant: PlantDefinition | None = None,
    max_iter: int = 60,
    fd_step: float = 1e-6,
    cache: OracleCache | None = None,
) -> OracleResult:
    """Optimise each start state's open-loop values (deterministic; see module docstring).

    With a ``cache``, a problem solved before is answered by replaying its stored values."""
    key = cache.key(spec, starts, max_iter, fd_step) if cache is not None else ""
    if cache is not None:
        stored = cache.get(key, (starts.m, spec.episode_minutes, len(spec.elements)))
        if stored is not None:
            logger.info("oracle over %d scenarios: from the cache (%s)", starts.m, key[:12])
            return OracleResult(stored, run_values(spec, starts, stored, plant), 0, 0, True)
    result = _optimise(spec, starts, plant, max_iter, fd_step)
    if cache is not None:
        cache.put(key, result.values)
    return result


def _optimise(
    spec: EnvSpec,
    starts: StartStates,
    plant: PlantDefinition | None,
    max_iter: int,
    fd_step: float,
) -> OracleResult:
    probs = _Problems(spec, starts, plant, fd_step)
    rule = probs.rule_start()
    for s in range(starts.m):
        probs.add(s, rule[s])
        probs.add(s, np.zeros(probs.dim))
    n = len(probs.scenario)
    lockstep = _Lockstep(n, probs.evaluate)
    iterations = [0] * n
    errors: list[BaseException] = []
    bounds = [(-1.0, 1.0)] * probs.dim

    def solve(p: int) -> None:
        last: list[_Evaluation] = []

        def at(x: FloatArray) -> _Evaluation:
            if not last or not np.array_equal(last[0].u, np.clip(x, -1.0, 1.0)):
                last[:] = [lockstep.request(p, x)]
            return last[0]

        try:
            # stage 1: robust least squares on the tracking residuals (Gauss-Newton steps:
            # one batch gives the whole Jacobian), soft-L1 loss ~ the seed's |e|
            fit = least_squares(
                lambda x: at(x).residual,
                probs.best_u[p],
                jac=lambda x: at(x).jacobian,
                bounds=(-1.0, 1.0),
                method="trf",
                loss="soft_l1",
                f_scale=0.1,
                max_nfev=max_iter,
            )
            iterations[p] += int(fit.nfev)
            # stage 2: the reward itself, floored at 0 by a narrow softplus
            probs.width[p] = 0.02
            last.clear()
            res = minimize(
                lambda x: (at(x).f, at(x).grad),
                np.clip(fit.x, -1.0, 1.0),
                jac=True,
                method="L-BFGS-B",
                bounds=bounds,
                options={"maxiter": max_iter, "maxfun": max(2 * max_iter, 10)},
            )
            iterations[p] += int(res.nit)
        except BaseException as exc:
            errors.append(exc)
        finally:
            lockstep.finish()

    threads = [threading.Thread(target=solve, args=(p,), daemon=True) for p in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    if errors:
        raise errors[0]
    best = np.empty((starts.m, probs.dim))
    best_true = np.full(starts.m, -np.inf)
    for p, s in enumerate(probs.scenario):
        if probs.best_true[p] > best_true[s]:
            best_true[s], best[s] = probs.best_true[p], probs.best_u[p]
    values = probs.values(best, np.arange(starts.m))
    rollout = run_values(spec, starts, values, plant)
    logger.info(
        "oracle over %d scenarios: mean reward %.3f after %d batched simulations",
        starts.m,
        float(rollout.total_reward.mean()),
        lockstep.calls,
    )
    return OracleResult(values, rollout, lockstep.calls, int(sum(iterations)))
