"""Fixed-step integrators for the batched plant RHS (opsynth.simulator.vam.integrate)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from opsynth.simulator.errors import IntegrationError
from opsynth.simulator.vam import integrate as ig

# A linear stiff system with eigenvalues -1e3 and -0.1 and non-orthogonal eigenvectors.
V = np.array([[1.0, 0.5], [0.3, 1.0]])
V_INV = np.linalg.inv(V)
A = V @ np.diag([-1e3, -0.1]) @ V_INV
X0 = np.array([[1.0, 2.0]])


def linear(x):
    return x @ A.T


def const_jacobian(j):
    return lambda x: np.broadcast_to(j, (x.shape[0], *j.shape))


def robertson(y):
    y1, y2, y3 = y[:, 0], y[:, 1], y[:, 2]
    r1, r2, r3 = 0.04 * y1, 1e4 * y2 * y3, 3e7 * y2**2
    return np.stack([-r1 + r2, r1 - r2 - r3, r3], axis=1)


# Robertson at t = 1 and t = 41 from a BDF run (within 1e-7 of Radau at rtol 1e-11; t = 1 is
# past the initial transient, where y2 = y3 = 0 makes the Jacobian blind to the stiffness).
ROB_REF = ig.reference_solution(
    robertson,
    np.array([1.0, 0.0, 0.0]),
    (0.0, 41.0),
    t_eval=np.array([1.0, 41.0]),
    method="BDF",
    rtol=1e-8,
    atol=1e-12,
)
ROB_1, ROB_41 = ROB_REF.x[0], ROB_REF.x[1]


def slow_error(x, t):
    exact = expm(A * t) @ X0[0]
    return abs((V_INV @ (x[0] - exact))[1])


# ----------------------------------------------------------------------------- ROS2 on stiff toys


@pytest.mark.parametrize("jac_factor", [1.0, 0.9])
def test_ros2_h1_stable_and_second_order_on_the_slow_mode(jac_factor):
    """h = 1 is 1000x the fast time constant; order 2 also with a wrong J (a W-method)."""
    jac = const_jacobian(jac_factor * A)
    errs = []
    for h in (1.0, 0.5, 0.25, 0.125):
        x = ig.ros2(linear, X0, h, round(10.0 / h), jacobian=jac)
        errs.append(slow_error(x, 10.0))
        assert abs((V_INV @ x[0])[0]) < 1e-6  # the fast mode is damped, not amplified
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 1.8) and np.all(orders < 2.2), orders
    assert errs[0] < 1e-2


def test_ros2_is_l_stable_one_step_kills_the_fast_mode():
    x = ig.ros2(linear, (V @ np.array([1.0, 0.0]))[None, :], 1.0, 1)
    # R(-1000) of ROS2 is O(1/z): one step leaves ~1e-3 of a unit fast mode, explicit Euler 999.
    assert abs((V_INV @ x[0])[0]) < 2e-3
    xe = ig.euler_step(linear, (V @ np.array([1.0, 0.0]))[None, :], 1.0)
    assert abs((V_INV @ xe[0])[0]) == pytest.approx(999.0)


@pytest.mark.parametrize("every", [1, 10, 40])
def test_ros2_robertson_stable_second_order_and_conserving(every):
    """Fresh or stale (reused over 10 or all 40 steps) FD Jacobian: stable, order ~2."""
    errs = []
    for h in (1.0, 0.5, 0.25):
        y = ig.ros2(robertson, ROB_1[None, :], h, round(40.0 / h), jacobian_every=every)
        assert abs(y.sum() - 1.0) < 1e-13  # the linear invariant y1 + y2 + y3 = 1
        assert np.all(y > 0)
        errs.append(np.max(np.abs(y[0] - ROB_41) / ROB_41))
    assert errs[-1] < 1e-3
    if every < 40:  # with J from t = 1 kept to t = 41 the error is not yet asymptotic at h = 1
        orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
        assert np.all(orders > 1.7), orders


def test_explicit_euler_unstable_at_h1_and_raises_on_overflow():
    with (
        np.errstate(over="ignore", invalid="ignore"),
        pytest.raises(IntegrationError, match="non-finite state at step"),
    ):
        ig.euler(linear, X0, 1.0, 200)
    # at 1/3 s (W3s) Euler is fine on the same system
    x = ig.euler(linear, X0, 1.0 / 1800.0, 1800)
    assert slow_error(x, 1.0) < 1e-3


# ----------------------------------------------------------------------------- batching


@pytest.mark.parametrize("method", ["solve", "inverse"])
def test_batched_equals_single_bit_for_bit(method):
    rng = np.random.default_rng(3)
    batch = ROB_1[None, :] * (1.0 + 0.05 * rng.random((5, 3)))
    batch /= batch.sum(axis=1, keepdims=True)
    out = ig.ros2(robertson, batch, 0.5, 12, jacobian_every=4, method=method)
    for i in range(batch.shape[0]):
        single = ig.ros2(robertson, batch[i : i + 1], 0.5, 12, jacobian_every=4, method=method)
        assert np.array_equal(out[i], single[0])
    again = ig.ros2(robertson, batch, 0.5, 12, jacobian_every=4, method=method)
    assert np.array_equal(out, again)
    e1 = ig.euler(robertson, batch, 1e-5, 20)
    assert np.array_equal(e1[2], ig.euler(robertson, batch[2:3], 1e-5, 20)[0])


def test_inverse_and_solve_agree():
    a = ig.ros2(robertson, ROB_1[None, :], 0.5, 20, jacobian_every=5, method="solve")
    b = ig.ros2(robertson, ROB_1[None, :], 0.5, 20, jacobian_every=5, method="inverse")
    np.testing.assert_allclose(a, b, rtol=1e-10)


# ----------------------------------------------------------------------------- errors


def test_nan_in_one_plant_raises_naming_it():
    def f(x):
        dx = linear(x)
        return np.where(np.arange(x.shape[0])[:, None] == 1, dx * np.nan, dx)

    with pytest.raises(IntegrationError, match=r"plants \[1\]"):
        ig.ros2(f, np.tile(X0, (3, 1)), 1.0, 2, jacobian=const_jacobian(A))
    with pytest.raises(IntegrationError, match="initial state"):
        ig.ros2(linear, np.array([[1.0, np.inf]]), 1.0, 2)
    with pytest.raises(IntegrationError, match="non-finite"):
        ig.euler(f, np.tile(X0, (3, 1)), 0.001, 3)


@pytest.mark.parametrize("method", ["solve", "inverse"])
def test_singular_stage_matrix_raises(method):
    h = 0.5
    jac = np.eye(2) / (ig.GAMMA_ROS2 * h)  # I - gamma h J = 0
    jacs = np.stack([-np.eye(2), jac])
    with pytest.raises(IntegrationError, match=r"singular ROS2 stage matrix.*plants \[1\]"):
        ig.ros2(linear, np.tile(X0, (2, 1)), h, 1, jacobian=lambda x: jacs, method=method)


# ----------------------------------------------------------------------------- Jacobians


def chain(x):
    """A tridiagonal nonlinear RHS: each state couples to its neighbours only."""
    left = np.concatenate([np.zeros((x.shape[0], 1)), x[:, :-1]], axis=1)
    right = np.concatenate([x[:, 1:], np.zeros((x.shape[0], 1))], axis=1)
    return -(x**3) + 0.5 * left * x - 0.2 * np.sin(right)


def test_coloured_jacobian_equals_dense_with_three_evaluations():
    m = 12
    sp = np.abs(np.subtract.outer(np.arange(m), np.arange(m))) <= 1
    pattern = ig.JacobianPattern.from_sparsity(sp)
    assert pattern.n_groups == 3
    calls = []

    def counted(x):
        calls.append(1)
        return chain(x)

    x = np.random.default_rng(1).normal(size=(4, m))
    fx = chain(x)
    jc = ig.fd_jacobian(counted, x, fx, pattern)
    assert len(calls) == 3
    jd = ig.fd_jacobian(chain, x, fx)
    np.testing.assert_array_equal(jc, jd)
    # and close to the analytic one
    ana = np.zeros((4, m, m))
    idx = np.arange(m)
    left = np.concatenate([np.zeros((4, 1)), x[:, :-1]], axis=1)
    ana[:, idx, idx] = -3 * x**2 + 0.5 * left
    ana[:, idx[1:], idx[:-1]] = 0.5 * x[:, 1:]
    ana[:, idx[:-1], idx[1:]] = -0.2 * np.cos(x[:, 1:])
    np.testing.assert_allclose(jc, ana, atol=1e-6)


def test_invalid_colouring_rejected():
    sp = np.ones((3, 3), dtype=bool)
    with pytest.raises(ValueError, match="share a row"):
        ig.JacobianPattern(sp, np.array([0, 0, 1]))


# ----------------------------------------------------------------------------- reference


def test_reference_solution_matches_the_exact_linear_solution():
    t = np.array([0.5, 2.0, 10.0])
    ref = ig.reference_solution(
        linear, X0, (0.0, 10.0), t_eval=t, method="BDF", rtol=1e-10, atol=1e-12
    )
    exact = np.stack([expm(A * ti) @ X0[0] for ti in t])
    np.testing.assert_allclose(ref.x, exact, rtol=1e-6, atol=1e-9)
    assert ref.x.shape == (3, 2) and ref.n_rhs > 0
    # and ROS2 at h = 1 stays within 1e-2 of it on the slow mode
    x = ig.ros2(linear, X0, 1.0, 10)
    assert slow_error(x, 10.0) < 1e-2


def test_stacked_jacobian_same_bits_and_found_sparsity():
    m = 9
    x = np.random.default_rng(2).normal(size=(3, m))
    sp = ig.sparsity_from_samples(chain, x[:1])
    expected = np.abs(np.subtract.outer(np.arange(m), np.arange(m))) <= 1
    np.testing.assert_array_equal(sp, expected)
    pattern = ig.JacobianPattern.from_sparsity(sp)
    calls = []

    def counted(z):
        calls.append(z.shape[0])
        return chain(z)

    a = ig.fd_jacobian(counted, x, chain(x), pattern, stack=True)
    assert calls == [3 * pattern.n_groups]  # one call for all colours
    b = ig.fd_jacobian(chain, x, chain(x), pattern)
    assert np.array_equal(a, b)


def test_reference_piecewise_holds_an_input_per_interval():
    """x' = A x + b u_k with u_k = -x_1(t_k) held over each 1-min interval (a sampled
    controller), against the exact zero-order-hold solution."""
    b = np.array([0.0, 1.0])

    def make_f(t, x):
        u = -x[1]
        return lambda z: z @ A.T + b * u

    grid = np.arange(0.0, 6.0)
    ref = ig.reference_piecewise(make_f, X0, grid, method="BDF", rtol=1e-10, atol=1e-12)
    # exact: augmented matrix exponential over each interval
    aug = np.zeros((3, 3))
    aug[:2, :2] = A
    aug[:2, 2] = b
    phi = expm(aug)
    x = X0[0].copy()
    for k in range(1, grid.size):
        x = (phi @ np.concatenate([x, [-x[1]]]))[:2]
        np.testing.assert_allclose(ref.x[k], x, rtol=1e-6, atol=1e-9)
    assert ref.t.shape == (6,) and ref.x.shape == (6, 2)
