"""OsqpClearanceQP: the box-plus-rows QP against a reference, padding, slack, quiet output."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

from mj_manipulator.control.cartesian_qp import OsqpSettings
from mj_manipulator.control.clearance_qp import OsqpClearanceQP

N = 7
TIGHT = OsqpSettings(eps_abs=1e-9, eps_rel=1e-9, max_iter=20000)


def _problem(rng, k):
    A = rng.normal(size=(N, N))
    H = A.T @ A + 0.5 * np.eye(N)  # well conditioned, so x is pinned down sharply
    g = rng.normal(size=N)
    upper = rng.uniform(0.5, 2.0, N)
    lower = -rng.uniform(0.5, 2.0, N)
    C = rng.normal(size=(k, N))
    b = rng.uniform(-1.0, 0.3, k)
    return H, g, lower, upper, C, b, np.maximum(b, 0.0)


def _reference(H, g, lower, upper, C, b, s_max, mu=10.0, rho=1.0):
    """The same problem solved by SLSQP on (x, s)."""
    k = b.size

    def f(z):
        x, s = z[:N], z[N:]
        return 0.5 * x @ H @ x + g @ x + mu * s.sum() + 0.5 * rho * s @ s

    def grad(z):
        return np.concatenate([H @ z[:N] + g, mu + rho * z[N:]])

    cons = {
        "type": "ineq",
        "fun": lambda z: C @ z[:N] + z[N:] - b,
        "jac": lambda z: np.hstack([C, np.eye(k)]),
    }
    bounds = list(zip(lower, upper, strict=True)) + [(0.0, s) for s in s_max]
    z0 = np.concatenate([np.zeros(N), s_max])
    out = scipy.optimize.minimize(
        f,
        z0,
        jac=grad,
        bounds=bounds,
        constraints=cons,
        method="SLSQP",
        options={"ftol": 1e-13, "maxiter": 1000},
    )
    return out.x[:N], out.x[N:], f


def _objective(H, g, x, s, mu=10.0, rho=1.0):
    return 0.5 * x @ H @ x + g @ x + mu * s.sum() + 0.5 * rho * s @ s


def test_matches_a_reference_solution_with_padded_rows():
    rng = np.random.default_rng(0)
    qp = OsqpClearanceQP(N, 6, TIGHT)
    for k in (3, 1, 6, 2, 0, 4):  # growing and shrinking: padded rows must not linger
        H, g, lower, upper, C, b, s_max = _problem(rng, k)
        sol = qp.solve(H, g, lower, upper, C, b, s_max)
        if k == 0:
            assert sol.status == "solved"
            assert np.all(sol.x >= lower - 1e-6) and np.all(sol.x <= upper + 1e-6)
            continue
        x_ref, s_ref, _ = _reference(H, g, lower, upper, C, b, s_max)
        # feasible, and no worse than the reference (strictly convex: then also close)
        assert np.all(C @ sol.x + sol.slack >= b - 1e-6)
        assert np.all(sol.x >= lower - 1e-6) and np.all(sol.x <= upper + 1e-6)
        assert _objective(H, g, sol.x, sol.slack) <= _objective(H, g, x_ref, s_ref) + 1e-8
        np.testing.assert_allclose(sol.x, x_ref, atol=1e-4)
        np.testing.assert_allclose(sol.slack, s_ref, atol=1e-4)
        active = C @ x_ref + s_ref - b < 1e-7
        assert np.all(sol.row_force[~active] < 1e-5)  # inactive rows carry no force


def test_hard_rows_without_slack_agree_when_nothing_asks_for_a_push_out():
    rng = np.random.default_rng(1)
    soft, hard = OsqpClearanceQP(N, 4, TIGHT), OsqpClearanceQP(N, 4, TIGHT, slack=False)
    for _ in range(5):
        H, g, lower, upper, C, b, _ = _problem(rng, 3)
        b = -np.abs(b)  # every row is met by x = 0
        a = soft.solve(H, g, lower, upper, C, b, np.zeros(3))
        c = hard.solve(H, g, lower, upper, C, b)
        np.testing.assert_allclose(a.x, c.x, atol=1e-6)
        assert np.all(c.slack == 0.0)


def test_rows_that_cannot_all_push_out_give_the_least_violating_step():
    """Two rows pushing opposite ways (a corner): neither pair may get closer."""
    qp = OsqpClearanceQP(N, 4, TIGHT)
    H, g = np.eye(N), np.zeros(N)
    c = np.zeros(N)
    c[0] = 1.0
    C = np.vstack([c, -c])
    b = np.array([0.2, 0.1])  # both want to move away at 0.2 and 0.1
    sol = qp.solve(H, g, -np.ones(N), np.ones(N), C, b, b.copy())
    assert np.all(C @ sol.x >= -1e-7)  # never closer
    assert np.all(sol.slack > 0.0)  # both push-outs given up in part
    np.testing.assert_allclose(C @ sol.x + sol.slack, b, atol=1e-6)
    # a joint box that forbids the push-out: the slack takes it, x stays inside the box
    sol = qp.solve(H, g, -np.ones(N), np.ones(N) * 1e-3, C[:1], b[:1], b[:1].copy())
    assert sol.x[0] <= 1e-3 + 1e-7 and sol.slack[0] == pytest.approx(0.2 - 1e-3, abs=1e-6)


def test_solves_print_nothing_and_arguments_are_checked(capfd):
    qp = OsqpClearanceQP(N, 2)
    H, g, lower, upper, C, b, s_max = _problem(np.random.default_rng(2), 2)
    for _ in range(3):
        qp.solve(H, g, lower, upper, C, b, s_max)
        qp.solve(H, g, np.full(N, -10.0), np.full(N, 10.0), C[:1], b[:1] - 5, s_max[:1] * 0)
    qp.reset()
    assert capfd.readouterr().out == ""
    with pytest.raises(ValueError, match="at most 2 rows"):
        qp.solve(H, g, lower, upper, np.zeros((3, N)), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="s_max"):
        qp.solve(H, g, lower, upper, C, b, None)
    with pytest.raises(ValueError, match="max_rows"):
        OsqpClearanceQP(N, 0)
