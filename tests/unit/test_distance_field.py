import numpy as np
import pytest
from scipy import ndimage

from liftnav.distance_field import distance_to_obstacles_m, update_distance_field

CELL, MAX = 0.05, 0.5


def test_distance_of_a_single_obstacle_is_euclidean_and_clamped():
    obstacle = np.zeros((30, 30, 30), bool)
    obstacle[15, 15, 15] = True
    distance = distance_to_obstacles_m(obstacle, CELL, MAX)
    assert distance[15, 15, 15] == 0
    assert distance[18, 19, 15] == np.float32(0.25)  # a 3-4-5 triangle
    assert distance[0, 0, 0] == np.float32(MAX)


def test_windowed_update_equals_a_full_recomputation():
    rng = np.random.default_rng(3)
    obstacle = rng.random((80, 70, 40)) > 0.97
    distance = distance_to_obstacles_m(obstacle, CELL, MAX)
    for _ in range(5):
        lo = rng.integers(0, [60, 50, 20])
        hi = lo + rng.integers(1, 15, size=3)
        box = tuple(slice(a, b) for a, b in zip(lo, hi))
        obstacle[box] = rng.random(obstacle[box].shape) > 0.5  # add and remove obstacles
        before = distance.copy()
        changed_lo, changed_hi = update_distance_field(
            distance, lambda box: obstacle[box], lo, hi, cell_size_m=CELL, max_distance_m=MAX
        )
        expected = np.minimum(ndimage.distance_transform_edt(~obstacle) * CELL, MAX)
        np.testing.assert_allclose(distance, expected, atol=1e-6)
        # the box it returns holds every cell whose distance changed, and the obstacles changed
        assert np.all(changed_lo <= lo) and np.all(changed_hi >= hi)
        outside = np.ones(distance.shape, bool)
        outside[tuple(slice(a, b) for a, b in zip(changed_lo, changed_hi))] = False
        assert not np.any((distance != before) & outside)


@pytest.mark.parametrize(
    ("shape", "density"), [((30, 40, 20), 0.01), ((17, 1, 33), 0.05), ((1, 1, 9), 0.2), ((40, 30, 25), 0.5)]
)
def test_compiled_transform_matches_scipy(shape, density):
    """The compiled transform against scipy's (another implementation), on grids from sparse to
    dense and degenerate ones (lines, one cell wide)."""
    rng = np.random.default_rng(7)
    obstacle = rng.random(shape) < density
    obstacle.reshape(-1)[0] = True
    expected = np.minimum(ndimage.distance_transform_edt(~obstacle) * CELL, 1.0)
    np.testing.assert_allclose(distance_to_obstacles_m(obstacle, CELL, 1.0), expected, atol=1e-6)
