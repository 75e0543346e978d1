"""L-BFGS on the trajectory cost, compiled end to end (numba): the two-loop recursion with a
backtracking Armijo line search (Nocedal & Wright, "Numerical Optimization", 2nd ed.,
Algorithms 7.4 and 7.5, and 3.1), updates skipped when the curvature s.y is not positive.
`run_chunk` minimises the trajectory cost; `on_objective` compiles the same loop for another
objective (the tests compare it with scipy's L-BFGS-B on Rosenbrock's function).

Why not scipy's L-BFGS-B: on this problem (20-160 control points, a 10 us compiled cost) its
Python driver spent ~140 us per iteration around the cost, 90 % of a plan. Here the loop and
the cost run in one compiled function; the caller runs it in chunks of iterations, checking the
clock in between (numba has no clock), the curvature memory carried across chunks.
"""

import types

import numba
import numpy as np

from services.planner.costs import _cost_and_gradient

CONVERGED, RUNNING = 1, 0


class LbfgsState:
    """The iterate and the curvature memory between chunks."""

    def __init__(self, x0: np.ndarray, memory: int) -> None:
        self.x = np.ascontiguousarray(x0, np.float64).copy()
        self.f = np.zeros(1)  # the cost at x, once evaluated
        self.g = np.zeros_like(self.x)
        self.s = np.zeros((memory, len(self.x)))
        self.y = np.zeros((memory, len(self.x)))
        self.rho = np.zeros(memory)
        self.counters = np.zeros(3, np.int64)  # stored pairs, index of the oldest, iterations done


@numba.njit(cache=True)
def trajectory_objective(x, args):
    """(cost, gradient) at the free control points x (flattened); args = (start, goal, b0, b1,
    b2, b3, band, field, origin, cell_size_m, coefficients, quadrature, margins_m), as costs.py takes them."""
    start, goal, b0, b1, b2, b3, band, field, origin, cell_size_m, coefficients, quadrature, margins_m = args
    n_free = x.size // 3
    q = np.empty((n_free + 2, 3))
    q[0] = start
    q[1:-1] = x.reshape(n_free, 3)
    q[-1] = goal
    f, gradient = _cost_and_gradient(
        q, b0, b1, b2, b3, band, field, origin, cell_size_m, coefficients, quadrature, margins_m
    )
    return f, gradient[1:-1].copy().reshape(-1)


def _run_chunk(x, f, g, s_mem, y_mem, rho, counters, iterations, first_step_m, gtol, ftol, args):
    """Runs up to `iterations` more iterations in place on OBJECTIVE(x, args) -> (f, gradient),
    a compiled global; CONVERGED or RUNNING."""
    memory = rho.size
    if counters[2] == 0:
        f[0], g[:] = OBJECTIVE(x, args)
    alpha = np.zeros(memory)
    for _ in range(iterations):
        if np.max(np.abs(g)) < gtol:
            return CONVERGED
        stored, oldest = counters[0], counters[1]
        d = g.copy()
        for i in range(stored - 1, -1, -1):
            j = (oldest + i) % memory
            alpha[j] = rho[j] * np.dot(s_mem[j], d)
            d -= alpha[j] * y_mem[j]
        if stored > 0:
            newest = (oldest + stored - 1) % memory
            d *= np.dot(s_mem[newest], y_mem[newest]) / np.dot(y_mem[newest], y_mem[newest])
        else:
            d *= first_step_m / np.max(np.abs(g))  # the first step moves a control point first_step_m
        for i in range(stored):
            j = (oldest + i) % memory
            beta = rho[j] * np.dot(y_mem[j], d)
            d += s_mem[j] * (alpha[j] - beta)
        d = -d
        slope = np.dot(g, d)
        if slope >= 0.0:  # not a descent direction: forget the curvature, go down the gradient
            counters[0] = 0
            d = -g * (first_step_m / np.max(np.abs(g)))
            slope = np.dot(g, d)
        step = 1.0
        accepted = False
        for _ in range(30):
            x_new = x + step * d
            f_new, g_new = OBJECTIVE(x_new, args)
            if f_new <= f[0] + 1e-4 * step * slope:
                accepted = True
                break
            step *= 0.5
        counters[2] += 1
        if not accepted:
            return CONVERGED  # no decrease along a descent direction: as flat as it gets
        s_new, y_new = x_new - x, g_new - g
        sy = np.dot(s_new, y_new)
        if sy > 1e-12:
            if counters[0] < memory:
                j = (counters[1] + counters[0]) % memory
                counters[0] += 1
            else:
                j = counters[1]
                counters[1] = (counters[1] + 1) % memory
            s_mem[j], y_mem[j], rho[j] = s_new, y_new, 1.0 / sy
        decrease = f[0] - f_new
        x[:], f[0], g[:] = x_new, f_new, g_new
        if decrease <= ftol * max(abs(f_new), 1.0):
            return CONVERGED
    return RUNNING


OBJECTIVE = trajectory_objective
run_chunk = numba.njit(cache=True)(_run_chunk)


def on_objective(objective):
    """The same L-BFGS loop compiled for objective(x, args) -> (f, gradient), itself njit-compiled."""
    loop = types.FunctionType(
        _run_chunk.__code__, {**globals(), "OBJECTIVE": objective}, f"run_chunk_{objective.__name__}"
    )
    return numba.njit(loop)
