"""The B-spline optimiser (paper III-B) on analytic ground truth: basis properties, the analytic
gradient against finite differences, and clearance around a pillar for both profiles."""

from dataclasses import replace

import numpy as np
import pytest

from liftnav.distance_field import SurfaceDistanceField, distance_to_obstacles_m
from liftnav.messages import MapSlices
from liftnav.polyline import path_length_m, resample
from services.planner.astar import astar
from services.planner.bspline import basis_matrices
from services.planner.costs import CostParams, cost_and_gradient
from services.planner.grid import GridParams, InflatedGrid
from services.planner.spline_optimizer import (
    FAST,
    FAST_SUMS,
    PAPER,
    lbfgs_iterations,
    optimise_spline,
    seed_control_points,
)
from tests.conftest import box_room_states
from tests.unit.test_planning import distance_to_occupied_m

CELL = 0.05


def test_basis_is_a_partition_of_unity_that_interpolates_the_ends():
    b0, b1, b2, b3 = basis_matrices(12, 8, 50)
    np.testing.assert_allclose(b0.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(b1.sum(axis=1), 0.0, atol=1e-9)
    assert b0[0, 0] == pytest.approx(1.0) and b0[-1, -1] == pytest.approx(1.0)
    line = np.linspace([0.0, 0.0, 0.0], [3.0, 0.0, 0.0], 12)  # collinear, evenly spaced control points
    np.testing.assert_allclose((b0 @ line)[:, 1:], 0.0, atol=1e-12)
    np.testing.assert_allclose((b3 @ line)[:, 1:], 0.0, atol=1e-6)  # all motion along the line
    with pytest.raises(ValueError):
        basis_matrices(8, 8, 10)


def _room_field() -> SurfaceDistanceField:
    states = box_room_states()
    return SurfaceDistanceField(distance_to_obstacles_m(states == MapSlices.OCCUPIED, CELL, 1.0), np.zeros(3), CELL)


@pytest.mark.parametrize("params", [CostParams(), FAST.cost], ids=lambda p: p.form)
def test_analytic_gradient_matches_finite_differences(params):
    field = _room_field()
    rng = np.random.default_rng(0)
    control = np.linspace([0.4, 1.0, 0.7], [2.6, 1.5, 0.8], 12) + rng.normal(scale=0.05, size=(12, 3))
    bases = basis_matrices(12, 8, 100)
    _, gradient = cost_and_gradient(control, bases, field, params, 2.5)
    numeric = np.zeros_like(control)
    for index in np.ndindex(*control.shape):
        step = np.zeros_like(control)
        step[index] = 1e-6
        numeric[index] = (
            cost_and_gradient(control + step, bases, field, params, 2.5)[0]
            - cost_and_gradient(control - step, bases, field, params, 2.5)[0]
        ) / 2e-6
    np.testing.assert_allclose(gradient, numeric, rtol=1e-3, atol=1e-3 * max(1.0, np.abs(numeric).max()))


def test_the_integral_cost_of_a_curve_does_not_depend_on_its_sample_count_where_the_sums_do():
    field = _room_field()
    control = np.linspace([0.4, 1.0, 0.7], [2.6, 1.5, 0.8], 12)
    control[4:8, 1] -= 0.6  # a bend towards the pillar and the wall: every term non-zero
    costs = {
        form: [cost_and_gradient(control, basis_matrices(12, 8, n), field, params, 2.5)[0] for n in (100, 400)]
        for form, params in (("samples", CostParams()), ("integral", FAST.cost))
    }
    assert costs["integral"][1] == pytest.approx(costs["integral"][0], rel=0.02)
    assert costs["samples"][1] > 1.05 * costs["samples"][0]  # the repulsion summed per sample grows


def test_control_points_at_the_greville_abscissae_run_a_straight_seed_at_a_uniform_rate():
    seed = np.array([[0.0, 0.0, 0.5], [3.0, 0.0, 0.5]])
    for greville, jerk_bound in ((True, 1e-6), (False, None)):
        profile = replace(FAST, seed_at_greville=greville, control_spacing_m=0.2)  # 16 control points
        control = seed_control_points(seed, profile)
        _, b1, _, b3 = basis_matrices(len(control), profile.degree, 200)
        speed_u, jerk_u = np.linalg.norm(b1 @ control, axis=1), np.linalg.norm(b3 @ control, axis=1)
        if jerk_bound is not None:
            np.testing.assert_allclose(speed_u, 3.0, rtol=1e-9)  # du covers the same length everywhere
            assert jerk_u.max() < jerk_bound
        else:  # evenly spaced: the clamped ends bunch the parameter, the curve straight but far from uniform
            assert speed_u.min() < 0.7 * 3.0 and jerk_u.max() > 1000.0


@pytest.mark.parametrize("profile", [FAST, PAPER], ids=lambda p: p.name)
def test_optimised_spline_goes_around_a_pillar_with_clearance(profile):
    states = box_room_states()
    grid = InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams())
    field = SurfaceDistanceField(distance_to_obstacles_m(states == MapSlices.OCCUPIED, CELL, 1.0), np.zeros(3), CELL)
    start, goal = grid.cell_of([0.5, 1.25, 0.75]), grid.cell_of([2.5, 1.25, 0.75])
    seed = grid.centres(astar(grid.blocked, start, goal))
    control, bases = optimise_spline(seed, field, profile)
    samples = bases[0] @ control
    np.testing.assert_allclose(samples[0], seed[0])
    np.testing.assert_allclose(samples[-1], seed[-1])
    clearance = distance_to_occupied_m(states, resample(samples, 0.01))
    assert clearance.min() >= GridParams().robot_radius_m
    assert path_length_m(samples) < 1.25 * path_length_m(
        seed
    )  # the seed hugs the inflated pillar; the spline keeps its margin


def test_the_numba_cost_and_the_torch_cost_agree_in_value_and_gradient():
    """The fast profile's compiled cost (costs.py) and the paper profile's torch cost (adam.py)
    are one cost: the same J and dJ/dQ, autograd against the analytic gradient."""
    import torch

    from services.planner.adam import TorchCost

    states = box_room_states()
    field = SurfaceDistanceField(distance_to_obstacles_m(states == MapSlices.OCCUPIED, CELL, 1.0), np.zeros(3), CELL)
    rng = np.random.default_rng(1)
    bases = basis_matrices(16, 8, 120)
    torch_cost = TorchCost(bases, field, CostParams(), 2.5)
    for _ in range(5):  # paths through free space, the pillar's margin and the walls' clamp
        control = np.linspace([0.3, 1.0, 0.6], [2.7, 1.5, 0.9], 16) + rng.normal(scale=0.15, size=(16, 3))
        cost, gradient = cost_and_gradient(control, bases, field, CostParams(), 2.5)
        q = torch.tensor(control, requires_grad=True)
        loss = torch_cost(q)
        loss.backward()
        assert cost > 1.0  # the collision term counts
        np.testing.assert_allclose(loss.item(), cost, rtol=1e-9)
        np.testing.assert_allclose(q.grad.numpy(), gradient, rtol=1e-6, atol=1e-6)


def test_our_lbfgs_matches_scipy_on_the_rosenbrock_function():
    """The compiled L-BFGS loop (lbfgs.py) on another objective: it reaches the minimum (1, ..., 1)
    of the 10-d Rosenbrock function from the classic start, as scipy's L-BFGS-B does."""
    import numba
    from scipy.optimize import minimize, rosen, rosen_der

    from services.planner.lbfgs import CONVERGED, LbfgsState, on_objective

    @numba.njit
    def rosenbrock(x, _args):
        f, g = 0.0, np.zeros_like(x)
        for i in range(x.size - 1):
            r, s = x[i + 1] - x[i] ** 2, 1.0 - x[i]
            f += 100.0 * r * r + s * s
            g[i] += -400.0 * x[i] * r - 2.0 * s
            g[i + 1] += 200.0 * r
        return f, g

    x0 = np.tile([-1.2, 1.0], 5)
    np.testing.assert_allclose(rosenbrock(x0, ())[0], rosen(x0))
    np.testing.assert_allclose(rosenbrock(x0, ())[1], rosen_der(x0))
    state = LbfgsState(x0, memory=10)
    status = on_objective(rosenbrock)(
        state.x, state.f, state.g, state.s, state.y, state.rho, state.counters, 2000, 0.05, 1e-9, 1e-16, ()
    )
    reference = minimize(rosen, x0, jac=rosen_der, method="L-BFGS-B", options={"gtol": 1e-9, "ftol": 1e-16})
    assert status == CONVERGED and reference.success
    np.testing.assert_allclose(reference.x, 1.0, atol=1e-5)
    np.testing.assert_allclose(state.x, 1.0, atol=1e-5)
    assert state.f[0] < 1e-10 and reference.fun < 1e-10
    assert state.counters[2] < 3 * reference.nit  # iterations: of the same order as scipy's
    print(f"Rosenbrock 10-d: ours {state.counters[2]} iterations, scipy L-BFGS-B {reference.nit}")


def test_a_long_spline_gets_fewer_lbfgs_iterations_down_to_half():
    assert [lbfgs_iterations(FAST, n) for n in (12, 66, 100, 133, 400)] == [300, 300, 200, 150, 150]
    assert lbfgs_iterations(FAST_SUMS, 400) == FAST_SUMS.iterations  # no cap: as before issue 37
