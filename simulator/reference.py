"""Reference integration of the continuous model with ``scipy.integrate.solve_ivp``.

Slower than the DCS scheme of :meth:`FeedSectionModel.step`, and with the controllers as
continuous PI; used to check that scheme (``tests/simulator/test_reference.py``) and
available to anyone who wants a tolerance-controlled solution.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from opsynth.simulator.errors import IntegrationError
from opsynth.simulator.feed_section import FeedSectionModel, Inputs
from opsynth.simulator.malfunctions import DisturbanceSet


def integrate_continuous(
    model: FeedSectionModel,
    x0: NDArray[np.float64],
    inputs: Inputs,
    dist: DisturbanceSet,
    t_eval: NDArray[np.float64],
    method: str = "LSODA",
    rtol: float = 1e-8,
    atol: float = 1e-8,
) -> NDArray[np.float64]:
    """States at ``t_eval`` (minutes), shape (len(t_eval), n, N_STATES), from state ``x0``.

    Raises :class:`IntegrationError` with the solver's own message if it fails.
    """
    n, ns = x0.shape

    def f(t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        return model.rhs(t, y.reshape(n, ns), inputs, dist).ravel()

    try:
        sol = solve_ivp(
            f,
            (float(t_eval[0]), float(t_eval[-1])),
            x0.ravel(),
            method=method,
            t_eval=t_eval,
            rtol=rtol,
            atol=atol,
        )
    except (ValueError, ArithmeticError) as exc:
        raise IntegrationError(f"solve_ivp ({method}) raised: {exc}") from exc
    if not sol.success:
        raise IntegrationError(f"solve_ivp ({method}) failed at t={sol.t[-1]:.4g}: {sol.message}")
    if not np.isfinite(sol.y).all():
        raise IntegrationError(f"solve_ivp ({method}) returned non-finite states")
    states = np.asarray(sol.y.T.reshape(len(t_eval), n, ns))
    for t, x in zip(t_eval, states, strict=True):
        model.check(x, float(t))
    return states
