"""The B-spline optimiser (paper III-B) on analytic ground truth: basis properties, the analytic
gradient against finite differences, and clearance around a pillar for both profiles."""

import numpy as np
import pytest

from liftnav.distance_field import distance_to_obstacles_m
from liftnav.messages import MapSlices
from liftnav.polyline import path_length_m, resample
from services.planner.astar import astar
from services.planner.bspline import basis_matrices
from services.planner.costs import CostParams, SurfaceDistanceField, cost_and_gradient
from services.planner.grid import GridParams, InflatedGrid
from services.planner.spline_optimizer import FAST, PAPER, optimise_spline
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


def test_analytic_gradient_matches_finite_differences():
    states = box_room_states()
    field = SurfaceDistanceField(distance_to_obstacles_m(states == MapSlices.OCCUPIED, CELL, 1.0), np.zeros(3), CELL)
    rng = np.random.default_rng(0)
    control = np.linspace([0.4, 1.0, 0.7], [2.6, 1.5, 0.8], 12) + rng.normal(scale=0.05, size=(12, 3))
    bases = basis_matrices(12, 8, 100)
    _, gradient = cost_and_gradient(control, bases, field, CostParams(), 2.5)
    numeric = np.zeros_like(control)
    for index in np.ndindex(*control.shape):
        step = np.zeros_like(control)
        step[index] = 1e-6
        numeric[index] = (
            cost_and_gradient(control + step, bases, field, CostParams(), 2.5)[0]
            - cost_and_gradient(control - step, bases, field, CostParams(), 2.5)[0]
        ) / 2e-6
    np.testing.assert_allclose(gradient, numeric, rtol=1e-3, atol=1e-3)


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
