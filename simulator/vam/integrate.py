"""Fixed-step integrators for the batched whole-plant right-hand side (research note §5).

The plant's RHS is a pure function ``f(x) -> dx/dt`` of an (n, m) state array (n plants, m
states; the MVs are held over a step, so the caller closes over them). Everything here is
fixed-step, batched and free of data-dependent control flow, so the same inputs give the same
outputs bit for bit, and row i of a batch equals the same plant run alone.

- ``euler``: explicit Euler, as W3s integrates (h = 1/3 s = 1/180 min, W2 p.13). Just inside
  the stability bound of the reactor convection and absorber transfer modes (~0.4 s).
- ``ros2``: the two-stage linearly implicit Rosenbrock method ROS2 of Verwer, Spee, Blom &
  Hundsdorfer (SIAM J. Sci. Comput. 20 (1999) 1456), with gamma = 1 + 1/sqrt(2):

      (I - gamma h J) k1 = f(x_n)
      (I - gamma h J) k2 = f(x_n + h k1) - 2 k1
      x_{n+1} = x_n + (3/2) h k1 + (1/2) h k2

  It is L-stable with the exact Jacobian (the stability function vanishes at infinity because
  gamma^2 - 2 gamma + 1/2 = 0) and of order 2 for ANY matrix J (a W-method), so a Jacobian may
  be approximate and reused over several steps: one stage matrix, two linear solves and two RHS
  evaluations per step, no Newton loop (research note §5 items 1-2).
- ``fd_jacobian``: forward finite differences, batched, with an optional column colouring
  (``JacobianPattern``): columns of one colour share no row, so one RHS evaluation per colour.
- ``reference_solution`` (and ``reference_piecewise``, a new RHS per interval for what is
  discrete): ``scipy.integrate.solve_ivp`` (Radau or BDF) on one plant, the
  accuracy reference of research note §5 item 4.

Errors raise ``IntegrationError`` (``opsynth.simulator.errors``) naming the step, plants and
states: a singular stage matrix, or a non-finite state or derivative.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from opsynth.simulator.errors import IntegrationError

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]
Rhs = Callable[[FloatArray], FloatArray]
"""A batched autonomous right-hand side: (n, m) states -> (n, m) derivatives."""

GAMMA_ROS2: float = 1.0 + 1.0 / np.sqrt(2.0)
"""ROS2's gamma (Verwer et al. 1999): L-stable and positive."""


def _check_finite(x: FloatArray, what: str, step: int | None) -> None:
    ok = np.isfinite(x)
    if ok.all():
        return
    bad = np.argwhere(~ok)
    plants = sorted({int(i) for i in bad[:, 0]})
    states = sorted({int(j) for j in bad[:, 1]})[:10]
    when = f" at step {step}" if step is not None else ""
    raise IntegrationError(
        f"non-finite {what}{when}: plants {plants[:10]}, states {states}"
        f"{' ...' if bad.shape[0] > 10 else ''}"
    )


def _as_batch(x0: FloatArray) -> FloatArray:
    x = np.array(x0, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"states must be (n, m), got shape {x.shape}")
    return x


# ----------------------------------------------------------------------------- explicit Euler


def euler_step(f: Rhs, x: FloatArray, h: float) -> FloatArray:
    """One explicit Euler step x + h f(x) (W3s, W2 p.13)."""
    return x + h * f(x)


def euler(f: Rhs, x0: FloatArray, h: float, n_steps: int) -> FloatArray:
    """``n_steps`` explicit Euler steps of size h from x0 (n, m); checks finiteness each step."""
    x = _as_batch(x0)
    _check_finite(x, "initial state", None)
    for k in range(n_steps):
        x = x + h * f(x)
        _check_finite(x, "state", k + 1)
    return x


# ----------------------------------------------------------------------------- Jacobian


@dataclass(frozen=True, eq=False)
class JacobianPattern:
    """Structural sparsity (m, m) and a column colouring for finite-difference Jacobians.

    ``sparsity[i, j]`` is True where df_i/dx_j may be non-zero; ``groups[j]`` is the colour of
    column j. Columns of one colour must not share a row (checked), so they are perturbed
    together and each entry is read back from its own row.
    """

    sparsity: BoolArray
    groups: IntArray

    def __post_init__(self) -> None:
        sp = np.asarray(self.sparsity, dtype=bool)
        g = np.asarray(self.groups, dtype=np.int64)
        m = sp.shape[0]
        if sp.shape != (m, m) or g.shape != (m,):
            raise ValueError("sparsity must be (m, m) and groups (m,)")
        for colour in np.unique(g):
            if (sp[:, g == colour].sum(axis=1) > 1).any():
                raise ValueError(f"columns of colour {colour} share a row: not a valid colouring")
        sp.setflags(write=False)
        g.setflags(write=False)
        object.__setattr__(self, "sparsity", sp)
        object.__setattr__(self, "groups", g)

    @property
    def n_groups(self) -> int:
        return int(np.unique(self.groups).size)

    @classmethod
    def dense(cls, m: int) -> JacobianPattern:
        """Every entry may be non-zero: one colour per column (m RHS evaluations)."""
        return cls(np.ones((m, m), dtype=bool), np.arange(m, dtype=np.int64))

    @classmethod
    def from_sparsity(cls, sparsity: BoolArray) -> JacobianPattern:
        """Greedy colouring (columns in order, smallest colour whose rows are still free)."""
        sp = np.asarray(sparsity, dtype=bool)
        m = sp.shape[0]
        groups = np.empty(m, dtype=np.int64)
        used_rows: list[BoolArray] = []
        for j in range(m):
            rows = sp[:, j]
            for colour, used in enumerate(used_rows):
                if not (used & rows).any():
                    groups[j] = colour
                    used |= rows
                    break
            else:
                groups[j] = len(used_rows)
                used_rows.append(rows.copy())
        return cls(sp, groups)


def fd_jacobian(
    f: Rhs,
    x: FloatArray,
    fx: FloatArray | None = None,
    pattern: JacobianPattern | None = None,
    rel_step: float = 1.5e-8,
    scale: FloatArray | float = 1.0,
    stack: bool = False,
) -> FloatArray:
    """Batched forward-difference Jacobian (n, m, m) of f at x (n, m).

    Column j is perturbed by d_j = rel_step * max(|x_j|, scale_j) (per plant), all columns of a
    colour at once: one RHS call of shape (n, m) per colour, or, with ``stack=True``, a single
    call of shape (G n, m) for all G colours (faster; needs an f that takes any batch size, i.e.
    one that does not close over (n, ...) arrays). Both give the same bits. ``scale`` (m,) or
    scalar is the typical size of each state (so a state near zero still gets a useful step).
    """
    x = _as_batch(x)
    n, m = x.shape
    pattern = JacobianPattern.dense(m) if pattern is None else pattern
    if pattern.sparsity.shape != (m, m):
        raise ValueError(f"pattern is for {pattern.sparsity.shape[0]} states, x has {m}")
    f0 = f(x) if fx is None else fx
    d = rel_step * np.maximum(np.abs(x), np.asarray(scale, dtype=np.float64))
    # Round the step so that x + d is exactly representable (the usual FD trick).
    d = (x + d) - x
    colours = np.unique(pattern.groups)
    masks = pattern.groups[None, :] == colours[:, None]  # (G, m)
    if stack:
        xp = x[None] + np.where(masks[:, None, :], d[None], 0.0)  # (G, n, m)
        dfs = f(xp.reshape(colours.size * n, m)).reshape(colours.size, n, m) - f0[None]
    jac = np.zeros((n, m, m))
    for g in range(colours.size):
        cols = masks[g]
        df = dfs[g] if stack else f(x + np.where(cols, d, 0.0)) - f0
        # Each row i of this colour belongs to the one column j of the colour with sp[i, j].
        block = pattern.sparsity[:, cols]  # (m, k)
        jac[:, :, cols] = np.where(block[None], df[:, :, None] / d[:, None, cols], 0.0)
    return jac


def sparsity_from_samples(
    f: Rhs,
    x: FloatArray,
    n_probes: int = 3,
    spread: float = 1e-3,
    seed: int = 0,
    scale: FloatArray | float = 1.0,
) -> BoolArray:
    """A structural sparsity pattern (m, m) found numerically, for ``JacobianPattern``.

    The union of the non-zeros of dense FD Jacobians at x (n, m) and at ``n_probes - 1``
    points perturbed by a relative ``spread`` (so an entry that happens to vanish at x is
    still found). Costs m RHS calls per probe: do it once, offline.
    """
    x = _as_batch(x)
    rng = np.random.default_rng(seed)
    found = np.zeros((x.shape[1], x.shape[1]), dtype=bool)
    for k in range(n_probes):
        xk = x if k == 0 else x * (1.0 + spread * rng.standard_normal(x.shape))
        found |= (fd_jacobian(f, xk, scale=scale) != 0.0).any(axis=0)
    return found


# ----------------------------------------------------------------------------- ROS2


class StageMatrix(NamedTuple):
    """The ROS2 stage matrix I - gamma h J of n plants, ready to solve with.

    ``method="solve"`` keeps the matrix and solves each stage with ``numpy.linalg.solve``
    (LU per solve); ``"inverse"`` stores its inverse once, so each stage is a matrix-vector
    product (worth it when the Jacobian is reused over several steps).
    """

    matrix: FloatArray
    """(n, m, m) I - gamma h J, or its inverse for method 'inverse'."""
    h: float
    method: str


def _singular_plants(mat: FloatArray) -> list[int]:
    with np.errstate(all="ignore"):
        cond = np.linalg.cond(mat)
    return [int(i) for i in np.flatnonzero(~np.isfinite(cond) | (cond > 1e15))]


def stage_matrix(
    jac: FloatArray, h: float, method: Literal["solve", "inverse"] = "solve"
) -> StageMatrix:
    """I - gamma h J for a batched Jacobian (n, m, m); raises IntegrationError if singular."""
    jac = np.asarray(jac, dtype=np.float64)
    m = jac.shape[-1]
    mat = np.eye(m) - (GAMMA_ROS2 * h) * jac
    _check_finite(mat.reshape(mat.shape[0], -1), "stage matrix (Jacobian)", None)
    if method == "inverse":
        try:
            inv: FloatArray = np.asarray(np.linalg.inv(mat), dtype=np.float64)
        except np.linalg.LinAlgError as err:
            raise IntegrationError(
                f"singular ROS2 stage matrix I - gamma h J (h = {h}): plants "
                f"{_singular_plants(mat)}"
            ) from err
        _check_finite(inv.reshape(inv.shape[0], -1), "inverse stage matrix", None)
        return StageMatrix(inv, float(h), "inverse")
    if method != "solve":
        raise ValueError(f"method must be 'solve' or 'inverse', got {method!r}")
    return StageMatrix(mat, float(h), "solve")


def _stage_solve(stage: StageMatrix, rhs: FloatArray, step: int | None) -> FloatArray:
    if stage.method == "inverse":
        out = np.matmul(stage.matrix, rhs[:, :, None])[:, :, 0]
    else:
        try:
            out = np.linalg.solve(stage.matrix, rhs[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError as err:
            when = f" at step {step}" if step is not None else ""
            raise IntegrationError(
                f"singular ROS2 stage matrix I - gamma h J (h = {stage.h}){when}: plants "
                f"{_singular_plants(stage.matrix)}"
            ) from err
    return out


def ros2_step(
    f: Rhs,
    x: FloatArray,
    stage: StageMatrix,
    fx: FloatArray | None = None,
    step: int | None = None,
) -> FloatArray:
    """One ROS2 step of size ``stage.h`` from x (n, m) with a (possibly stale) stage matrix.

    ``fx`` is f(x) if the caller has it already (e.g. from the Jacobian evaluation).
    """
    h = stage.h
    f0 = f(x) if fx is None else fx
    _check_finite(f0, "derivative", step)
    k1 = _stage_solve(stage, f0, step)
    f1 = f(x + h * k1)
    _check_finite(f1, "derivative (stage 2)", step)
    k2 = _stage_solve(stage, f1 - 2.0 * k1, step)
    x_new = x + (1.5 * h) * k1 + (0.5 * h) * k2
    _check_finite(x_new, "state", step)
    return x_new


def ros2(
    f: Rhs,
    x0: FloatArray,
    h: float,
    n_steps: int,
    jacobian_every: int = 1,
    pattern: JacobianPattern | None = None,
    jacobian: Callable[[FloatArray], FloatArray] | None = None,
    method: Literal["solve", "inverse"] = "solve",
    scale: FloatArray | float = 1.0,
    stack: bool = False,
) -> FloatArray:
    """``n_steps`` ROS2 steps of size h from x0 (n, m).

    The Jacobian (``jacobian(x)`` if given, else ``fd_jacobian`` with ``pattern``) is evaluated
    at the first step and then every ``jacobian_every`` steps, and reused in between (the
    W-method of research note §5; order 2 holds for any J). The step count and the refresh
    schedule are fixed, so the cost is too.

    To reuse a Jacobian across calls (e.g. over control intervals whose MVs change the RHS
    closure), drive the pieces directly::

        stage = stage_matrix(fd_jacobian(f, x, pattern=p), h, "inverse")
        for _ in range(k):
            x = ros2_step(f, x, stage)

    Cost at plant size (n = 64, m = 246; a loaded 2-core machine, one BLAS thread): batched
    ``numpy.linalg.inv`` of the stage matrices 0.4-0.7 s, ``solve`` 0.16-0.3 s per stage, one
    ``inverse`` stage product 2-10 ms. Multi-threaded OpenBLAS on the loaded machine was ~10x
    slower (set ``OPENBLAS_NUM_THREADS=1``). So refresh rarely, or go block-sparse.
    """
    if jacobian_every < 1:
        raise ValueError("jacobian_every must be >= 1")
    x = _as_batch(x0)
    _check_finite(x, "initial state", None)
    stage: StageMatrix | None = None
    for k in range(n_steps):
        fx: FloatArray | None = None
        if k % jacobian_every == 0:
            fx = f(x)
            _check_finite(fx, "derivative", k + 1)
            jac = (
                jacobian(x)
                if jacobian is not None
                else fd_jacobian(f, x, fx, pattern, scale=scale, stack=stack)
            )
            stage = stage_matrix(jac, h, method)
        assert stage is not None
        x = ros2_step(f, x, stage, fx, step=k + 1)
    return x


# ----------------------------------------------------------------------------- reference


class ReferenceSolution(NamedTuple):
    """A ``solve_ivp`` trajectory of one plant."""

    t: FloatArray
    """(k,) output times, min."""
    x: FloatArray
    """(k, m) states at those times."""
    n_rhs: int
    """RHS evaluations used (scipy's nfev)."""


def reference_solution(
    f: Rhs,
    x0: FloatArray,
    t_span: tuple[float, float],
    t_eval: FloatArray | None = None,
    method: Literal["Radau", "BDF"] = "Radau",
    rtol: float = 1e-8,
    atol: float | FloatArray = 1e-10,
    pattern: JacobianPattern | None = None,
) -> ReferenceSolution:
    """Integrate ONE plant (x0 of shape (m,) or (1, m)) with scipy's Radau or BDF.

    The batched ``f`` is called with a (1, m) array. ``pattern`` passes its sparsity to
    scipy (``jac_sparsity``), which then colours the finite differences itself. Raises
    IntegrationError if the solver fails.
    """
    from scipy.integrate import solve_ivp

    y0 = np.asarray(x0, dtype=np.float64).reshape(-1)
    m = y0.shape[0]

    def fun(_t: float, y: FloatArray) -> FloatArray:
        return np.asarray(f(y.reshape(1, m)), dtype=np.float64).reshape(m)

    options: dict[str, Any] = {}
    if pattern is not None:
        options["jac_sparsity"] = pattern.sparsity
    sol = solve_ivp(fun, t_span, y0, method=method, t_eval=t_eval, rtol=rtol, atol=atol, **options)
    if not sol.success:
        raise IntegrationError(f"solve_ivp ({method}) failed: {sol.message}")
    return ReferenceSolution(np.asarray(sol.t), np.asarray(sol.y).T, int(sol.nfev))


def reference_piecewise(
    make_f: Callable[[float, FloatArray], Rhs],
    x0: FloatArray,
    t_grid: FloatArray,
    method: Literal["Radau", "BDF"] = "Radau",
    rtol: float = 1e-8,
    atol: float | FloatArray = 1e-10,
    pattern: JacobianPattern | None = None,
) -> ReferenceSolution:
    """``reference_solution`` over a grid of intervals with a new RHS on each.

    On [t_k, t_{k+1}] it integrates ``make_f(t_k, x_k)`` (x_k of shape (m,)), so the caller can
    update whatever is discrete there: the analyser loops' sample-and-hold, MVs held per
    interval, a disturbance switched on. Returns the states at the grid times.
    """
    grid = np.asarray(t_grid, dtype=np.float64)
    x = np.asarray(x0, dtype=np.float64).reshape(-1)
    xs = [x]
    n_rhs = 0
    for t_a, t_b in itertools.pairwise(grid):
        f = make_f(float(t_a), x)
        sol = reference_solution(
            f,
            x,
            (float(t_a), float(t_b)),
            t_eval=np.array([t_b]),
            method=method,
            rtol=rtol,
            atol=atol,
            pattern=pattern,
        )
        x = sol.x[-1]
        xs.append(x)
        n_rhs += sol.n_rhs
    return ReferenceSolution(grid, np.stack(xs), n_rhs)
