"""The fast paths give the same answers: the sparse ROS2 stage matrix (one block-diagonal
SuperLU for the batch) and the Jacobian's non-zero values (``fd_jacobian_values``)."""

from __future__ import annotations

import numpy as np
import pytest

from opsynth.simulator.errors import IntegrationError
from opsynth.simulator.vam import integrate as ig

M = 30


def _structure() -> np.ndarray:
    """Two 'units' (tridiagonal chains) coupled through a few 'stream' entries, like the plant."""
    idx = np.arange(M)
    sp = np.abs(np.subtract.outer(idx, idx)) <= 1
    sp[14, 15] = sp[15, 14] = False  # the units ...
    sp[0, 20] = sp[25, 3] = sp[16, 9] = True  # ... and their streams
    return sp


SP = _structure()
PATTERN = ig.JacobianPattern.from_sparsity(SP)
R, C = np.nonzero(SP)


def plant(x):
    """A stiff nonlinear RHS with exactly the structure SP (fast -50 /min diagonal)."""
    out = -50.0 * x - x**3
    for i, j in zip(R, C, strict=True):
        if i != j:
            out[:, i] += (0.3 + 0.01 * i) * np.sin(x[:, j])
    return out


def _batch(n, seed=0):
    return np.random.default_rng(seed).normal(size=(n, M))


def test_jacobian_values_are_the_dense_jacobians_entries_bit_for_bit():
    x = _batch(5)
    fx = plant(x)
    dense = ig.fd_jacobian(plant, x, fx, PATTERN)
    r, c = PATTERN.nonzeros
    assert np.array_equal(r, R) and np.array_equal(c, C)
    for stack, max_rows in ((False, 8192), (True, 8192), (True, 7)):  # 7 rows: one colour/call
        vals = ig.fd_jacobian_values(plant, x, PATTERN, fx, stack=stack, max_rows=max_rows)
        assert vals.shape == (5, SP.sum())
        assert np.array_equal(vals, dense[:, r, c])


def test_sparse_stage_solve_equals_the_dense_solve():
    x = _batch(6)
    jac = ig.fd_jacobian(plant, x, pattern=PATTERN)
    b = _batch(6, seed=1)
    dense = ig._stage_solve(ig.stage_matrix(jac, 0.5, "solve"), b, None)
    sparse = ig.stage_matrix(jac, 0.5, "sparse", SP)
    assert sparse.method == "sparse" and sparse.perm is not None
    assert sorted(sparse.perm) == list(range(M))
    np.testing.assert_allclose(ig._stage_solve(sparse, b, None), dense, rtol=1e-12, atol=1e-14)
    # from the values alone (no (n, m, m) array): the same bits
    r, c = PATTERN.nonzeros
    from_values = ig.sparse_stage_matrix(jac[:, r, c], PATTERN, 0.5)
    assert np.array_equal(ig._stage_solve(from_values, b, None), ig._stage_solve(sparse, b, None))
    # the union of the batch's non-zeros as the structure (no sparsity given)
    guessed = ig.stage_matrix(jac, 0.5, "sparse")
    np.testing.assert_allclose(ig._stage_solve(guessed, b, None), dense, rtol=1e-12, atol=1e-14)


def test_sparse_ros2_batched_rows_equal_single_plants_bit_for_bit():
    x0 = _batch(4, seed=2)
    out = ig.ros2(plant, x0, 0.5, 6, jacobian_every=3, pattern=PATTERN, method="sparse")
    for i in range(4):
        one = ig.ros2(plant, x0[i : i + 1], 0.5, 6, jacobian_every=3, pattern=PATTERN,
                      method="sparse")  # fmt: skip
        assert np.array_equal(out[i], one[0])
    again = ig.ros2(plant, x0, 0.5, 6, jacobian_every=3, pattern=PATTERN, method="sparse")
    assert np.array_equal(out, again)
    ref = ig.ros2(plant, x0, 0.5, 6, jacobian_every=3, pattern=PATTERN, method="inverse")
    np.testing.assert_allclose(out, ref, rtol=1e-11, atol=1e-13)
    assert np.abs(out).max() < 0.5 * np.abs(x0).max()  # stiff decay, stable at h = 0.5


def test_singular_sparse_stage_matrix_names_the_plant():
    h = 0.5
    jacs = np.stack([-np.eye(M), np.eye(M) / (ig.GAMMA_ROS2 * h)])  # plant 1: I - gamma h J = 0
    with pytest.raises(IntegrationError, match=r"singular ROS2 stage matrix.*plants \[1\]"):
        ig.stage_matrix(jacs, h, "sparse", SP)


def test_wrong_shapes_are_rejected():
    with pytest.raises(ValueError, match="sparsity"):
        ig.stage_matrix(np.zeros((1, M, M)), 1.0, "sparse", np.ones((3, 3), dtype=bool))
    with pytest.raises(ValueError, match="values must be"):
        ig.sparse_stage_matrix(np.zeros((1, 3)), PATTERN, 1.0)


def test_plant_jacobian_with_shared_unit_evaluations_is_bit_for_bit_the_full_one(monkeypatch):
    """The whole plant's stacked FD Jacobian evaluates the reactor, the column and its bubble
    points once for the copies (colours) whose inputs to them are the same: the same bits as
    evaluating them for every colour (two perturbed plants, so the rows differ)."""
    from opsynth.simulator.vam import model
    from opsynth.simulator.vam import plant as vp

    n = 2
    X, cs, aux = vp._initial(n)
    X = X * (1.0 + 1e-4 * np.random.default_rng(3).standard_normal(X.shape))
    f = vp._make_rhs(cs, model.Disturbances.none(n), aux, np.zeros(n), np.zeros(n, dtype=bool))
    pattern = vp.jacobian_pattern()
    f0 = f(X)
    calls = []
    rhs = model.rhs

    def spy(*args, dedupe=False, **kwargs):
        calls.append(dedupe)
        return rhs(*args, dedupe=dedupe, **kwargs)

    monkeypatch.setattr(model, "rhs", spy)
    shared = ig.fd_jacobian_values(f, X, pattern, f0, scale=vp._SCALE, stack=True)
    assert calls == [True]  # one stacked call of 106 colours x 2 plants
    monkeypatch.setattr(model, "rhs", lambda *a, dedupe=False, **k: rhs(*a, **k))
    full = ig.fd_jacobian_values(f, X, pattern, f0, scale=vp._SCALE, stack=True)
    assert np.array_equal(shared, full)


def test_deduplicated_units_give_each_row_its_own_answer():
    """Rows 0, 1 and 3 are copies, row 2 differs in one tray composition: with ``dedupe`` the
    reactor and column are evaluated for rows 0 and 2 only, and every output is unchanged."""
    from opsynth.simulator.vam import layout as lay
    from opsynth.simulator.vam import model, steady

    x = steady.states(4)
    x[2, lay.COLUMN.start + 5] += 1e-3
    assert model.first_equal_rows(x).tolist() == [0, 0, 2, 0]
    u = steady.mvs(4)
    aux = model.initial_aux(x, u)
    plain = model.rhs(x, u, model.Disturbances.none(4), aux, np.zeros(4))
    shared = model.rhs(x, u, model.Disturbances.none(4), aux, np.zeros(4), dedupe=True)
    for a, b in zip(plain, shared, strict=True):
        parts = zip(a, b, strict=True) if isinstance(a, tuple) else [(a, b)]
        for p, q in parts:
            assert np.array_equal(p, q)
