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
  (``JacobianPattern``): columns of one colour share no row, so one RHS evaluation per colour;
  ``fd_jacobian_values`` the same numbers at the structural non-zeros only.
- ``stage_matrix(..., "sparse")`` / ``sparse_stage_matrix``: the n stage matrices as one
  block-diagonal sparse LU (units couple only through streams: ~10 % non-zeros).
- ``reference_solution`` (and ``reference_piecewise``, a new RHS per interval for what is
  discrete): ``scipy.integrate.solve_ivp`` (Radau or BDF) on one plant, the
  accuracy reference of research note §5 item 4.

Errors raise ``IntegrationError`` (``opsynth.simulator.errors``) naming the step, plants and
states: a singular stage matrix, or a non-finite state or derivative.
"""

from __future__ import annotations

import functools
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

    @property
    def nonzeros(self) -> tuple[IntArray, IntArray]:
        """(rows, cols) of the structural non-zeros, row-major: the order of
        :func:`fd_jacobian_values`."""
        rows, cols = np.nonzero(self.sparsity)
        return rows.astype(np.int64), cols.astype(np.int64)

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


def fd_jacobian_values(
    f: Rhs,
    x: FloatArray,
    pattern: JacobianPattern,
    fx: FloatArray | None = None,
    rel_step: float = 1.5e-8,
    scale: FloatArray | float = 1.0,
    stack: bool = False,
    max_rows: int = 1024,
) -> FloatArray:
    """``fd_jacobian`` (same steps, same bits) returning only the structural non-zeros:
    (n, nnz) values at ``pattern.nonzeros``, for :func:`sparse_stage_matrix`.

    With ``stack=True`` the colours are evaluated in stacked calls of at most ``max_rows``
    rows (at least one colour per call), which bounds the memory of a large batch. The
    default 1024 is near the whole plant's cheapest rows: its RHS costs ~20 % more per row
    at 4096 rows than at 512-1024 (the column's 21 bubble points per row leave the cache),
    and 60 % more at 128.
    """
    x = _as_batch(x)
    n, m = x.shape
    if pattern.sparsity.shape != (m, m):
        raise ValueError(f"pattern is for {pattern.sparsity.shape[0]} states, x has {m}")
    f0 = f(x) if fx is None else fx
    d = rel_step * np.maximum(np.abs(x), np.asarray(scale, dtype=np.float64))
    d = (x + d) - x
    colours, colour_of = np.unique(pattern.groups, return_inverse=True)
    rows, cols = pattern.nonzeros
    entry_colour = colour_of[cols]
    values = np.empty((n, rows.size))
    per_call = max(1, max_rows // max(n, 1)) if stack else 1
    for g0 in range(0, colours.size, per_call):
        g1 = min(colours.size, g0 + per_call)
        masks = colour_of[None, :] == np.arange(g0, g1)[:, None]  # (k, m)
        if stack:
            xp = x[None] + np.where(masks[:, None, :], d[None], 0.0)  # (k, n, m)
            df = f(xp.reshape((g1 - g0) * n, m)).reshape(g1 - g0, n, m) - f0[None]
        else:
            df = (f(x + np.where(masks[0], d, 0.0)) - f0)[None]
        sel = np.flatnonzero((entry_colour >= g0) & (entry_colour < g1))
        # df[colour, :, row] -> (k_sel, n): numpy puts the advanced axes first
        values[:, sel] = df[entry_colour[sel] - g0, :, rows[sel]].T / d[:, cols[sel]]
    return values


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
    product (worth it when the Jacobian is reused over several steps); ``"sparse"`` factorises
    the n matrices once as one block-diagonal sparse matrix (scipy's SuperLU, one call for the
    batch; see :func:`stage_matrix`), and each stage is one sparse triangular solve.
    """

    matrix: FloatArray
    """(n, m, m) I - gamma h J, or its inverse for method 'inverse'; for method 'sparse' the
    stored entries (n, nnz) of I - gamma h J."""
    h: float
    method: str
    lu: Any = None
    """Method 'sparse': the SuperLU factors of the block-diagonal, column-permuted matrix."""
    perm: IntArray | None = None
    """Method 'sparse': the column order of each block (the same for every plant)."""
    layout: Any = None
    """Method 'sparse': the block structure (private)."""


def _singular_plants(mat: FloatArray) -> list[int]:
    with np.errstate(all="ignore"):
        cond = np.linalg.cond(mat)
    return [int(i) for i in np.flatnonzero(~np.isfinite(cond) | (cond > 1e15))]


@dataclass(frozen=True, eq=False)
class _SparseLayout:
    """One block's stage-matrix structure (the pattern plus the diagonal) in CSC form, its
    columns in COLAMD order, and where each entry comes from in the Jacobian's values."""

    m: int
    order: IntArray
    """Column k of the permuted block is column order[k] of the stage matrix."""
    rows: IntArray
    """(nnz,) row of each stored entry, CSC order of the permuted block."""
    cols: IntArray
    """(nnz,) original (unpermuted) column of each stored entry."""
    indptr: IntArray
    """(m + 1,) CSC column pointers of one block."""
    source: IntArray
    """(nnz,) index of the entry in the pattern's non-zero list (``JacobianPattern.nonzeros``,
    row-major), or -1 for a diagonal entry that is not in the pattern."""
    diagonal: BoolArray
    """(nnz,) the entry is on the diagonal (gets the identity)."""


@functools.lru_cache(maxsize=16)
def _layout(structure: bytes, m: int) -> _SparseLayout:
    from scipy.sparse import csc_matrix
    from scipy.sparse.linalg import splu

    pattern = np.frombuffer(structure, dtype=bool).reshape(m, m)
    full = pattern | np.eye(m, dtype=bool)
    # COLAMD's order depends on the structure only: take it from a dummy with that structure
    # and a dominant diagonal. SuperLU's perm_c sends column j to position perm_c[j].
    dummy = np.where(full, 1.0, 0.0) + (m + 1.0) * np.eye(m)
    order = np.argsort(splu(csc_matrix(dummy), permc_spec="COLAMD").perm_c).astype(np.int64)
    block = full[:, order]
    pcols, rows = np.nonzero(block.T)  # column-major = CSC entry order
    cols = order[pcols]
    indptr = np.concatenate([[0], np.cumsum(block.sum(axis=0))]).astype(np.int64)
    index = np.full((m, m), -1, dtype=np.int64)
    pr, pc = np.nonzero(pattern)
    index[pr, pc] = np.arange(pr.size)
    out = _SparseLayout(
        m=m,
        order=order,
        rows=rows.astype(np.int64),
        cols=cols.astype(np.int64),
        indptr=indptr,
        source=index[rows, cols],
        diagonal=rows == cols,
    )
    for arr in (out.order, out.rows, out.cols, out.indptr, out.source, out.diagonal):
        arr.setflags(write=False)
    return out


def _pattern_layout(sparsity: BoolArray) -> _SparseLayout:
    sp = np.ascontiguousarray(sparsity, dtype=bool)
    return _layout(sp.tobytes(), sp.shape[0])


def _dense_blocks(values: FloatArray, layout: _SparseLayout) -> FloatArray:
    """(n, m, m) dense stage matrices from stored values (n, nnz) (error reports only)."""
    dense = np.zeros((values.shape[0], layout.m, layout.m))
    dense[:, layout.rows, layout.cols] = values
    return dense


def _factor_blocks(values: FloatArray, layout: _SparseLayout, h: float) -> StageMatrix:
    """One SuperLU call on the block-diagonal matrix of n stage matrices (values (n, nnz))."""
    from scipy.sparse import csc_matrix
    from scipy.sparse.linalg import splu

    n, nnz = values.shape
    m = layout.m
    offsets = np.arange(n, dtype=np.int64) * m
    indices = (layout.rows[None, :] + offsets[:, None]).reshape(-1)
    indptr = np.concatenate(
        [
            (layout.indptr[None, :-1] + (np.arange(n, dtype=np.int64) * nnz)[:, None]).reshape(-1),
            [n * nnz],
        ]
    )
    big = csc_matrix((values.reshape(-1), indices, indptr), shape=(n * m, n * m))
    try:
        # NATURAL: the column order is ours, the same in every block, so SuperLU works block by
        # block and a plant's factors do not depend on the rest of the batch; panel_size 1
        # keeps the blocks' arithmetic apart.
        lu = splu(big, permc_spec="NATURAL", panel_size=1)
    except RuntimeError as err:  # SuperLU: "Factor is exactly singular"
        raise IntegrationError(
            f"singular ROS2 stage matrix I - gamma h J (h = {h}): plants "
            f"{_singular_plants(_dense_blocks(values, layout))}"
        ) from err
    return StageMatrix(values, float(h), "sparse", lu, layout.order, layout)


def sparse_stage_matrix(values: FloatArray, pattern: JacobianPattern, h: float) -> StageMatrix:
    """The ``"sparse"`` stage matrix from a Jacobian given by its values (n, nnz) at
    ``pattern.nonzeros`` (what :func:`fd_jacobian_values` returns): no (n, m, m) array is
    ever formed, so it scales to large batches (n = 1024 dense would be 0.7 GB)."""
    vals = np.asarray(values, dtype=np.float64)
    layout = _pattern_layout(pattern.sparsity)
    n = vals.shape[0]
    if vals.ndim != 2 or vals.shape[1] != int(pattern.sparsity.sum()):
        raise ValueError(f"values must be (n, {int(pattern.sparsity.sum())}), got {vals.shape}")
    _check_finite(vals, "stage matrix (Jacobian)", None)
    jv = np.where(layout.source >= 0, vals[:, np.maximum(layout.source, 0)], 0.0)
    stage = np.where(layout.diagonal, 1.0, 0.0) - (GAMMA_ROS2 * h) * jv
    return _factor_blocks(stage.reshape(n, -1), layout, h)


def stage_matrix(
    jac: FloatArray,
    h: float,
    method: Literal["solve", "inverse", "sparse"] = "solve",
    sparsity: BoolArray | None = None,
) -> StageMatrix:
    """I - gamma h J for a batched Jacobian (n, m, m); raises IntegrationError if singular.

    ``method="sparse"`` exploits that the plant's units couple only through their streams
    (the whole plant's Jacobian has about 10 % non-zeros): the n matrices become one
    block-diagonal sparse matrix, each block's columns in the COLAMD order of the structural
    ``sparsity`` (m, m) (the ``JacobianPattern``'s; without it, the non-zeros of the batch),
    factorised by one SuperLU call. Every block gets the same column order and SuperLU then
    works block by block, so a plant's factors do not depend on the rest of the batch (when
    ``sparsity`` is given). Measured at plant size (m = 298 with the continuous loops, n = 64,
    one BLAS thread): factorisation 0.06-0.08 s against 0.4 s for the dense inverse, each
    stage solve 3-4 ms (the inverse's product 3 ms).
    """
    jac = np.asarray(jac, dtype=np.float64)
    m = jac.shape[-1]
    mat = np.eye(m) - (GAMMA_ROS2 * h) * jac
    _check_finite(mat.reshape(mat.shape[0], -1), "stage matrix (Jacobian)", None)
    if method == "sparse":
        pattern = (jac != 0.0).any(axis=0) if sparsity is None else np.asarray(sparsity, bool)
        if pattern.shape != (m, m):
            raise ValueError(f"sparsity is {pattern.shape}, the stage matrix ({m}, {m})")
        layout = _pattern_layout(pattern)
        return _factor_blocks(mat[:, layout.rows, layout.cols], layout, h)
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
        raise ValueError(f"method must be 'solve', 'inverse' or 'sparse', got {method!r}")
    return StageMatrix(mat, float(h), "solve")


def _stage_solve(stage: StageMatrix, rhs: FloatArray, step: int | None) -> FloatArray:
    if stage.method == "inverse":
        out = np.matmul(stage.matrix, rhs[:, :, None])[:, :, 0]
    elif stage.method == "sparse":
        assert stage.lu is not None and stage.perm is not None
        y = np.asarray(stage.lu.solve(np.ascontiguousarray(rhs).reshape(-1)), dtype=np.float64)
        out = np.empty_like(rhs)
        out[:, stage.perm] = y.reshape(rhs.shape)
        if not np.isfinite(out).all():
            when = f" at step {step}" if step is not None else ""
            raise IntegrationError(
                f"singular ROS2 stage matrix I - gamma h J (h = {stage.h}){when}: plants "
                f"{_singular_plants(_dense_blocks(stage.matrix, stage.layout))}"
            )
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
    method: Literal["solve", "inverse", "sparse"] = "solve",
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
    slower (set ``OPENBLAS_NUM_THREADS=1``). So refresh rarely, or go block-sparse:
    ``method="sparse"`` with a ``pattern`` evaluates only the Jacobian's structural non-zeros
    (``fd_jacobian_values``) and factorises the batch as one block-diagonal SuperLU
    (``sparse_stage_matrix``); at m = 298 (plant + continuous loops, 8,723 non-zeros,
    106 colours) and n = 64: factorisation 0.09-0.3 s, stage solve 4-5 ms; at n = 1024:
    1.7 s and 0.1 s, where the dense (n, m, m) arrays alone would take 0.7 GB each.
    The Jacobian itself (106 RHS evaluations per plant) is then the dominant cost.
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
            if method == "sparse" and jacobian is None and pattern is not None:
                values = fd_jacobian_values(f, x, pattern, fx, scale=scale, stack=stack)
                stage = sparse_stage_matrix(values, pattern, h)
            else:
                jac = (
                    jacobian(x)
                    if jacobian is not None
                    else fd_jacobian(f, x, fx, pattern, scale=scale, stack=stack)
                )
                stage = stage_matrix(jac, h, method, None if pattern is None else pattern.sparsity)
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
