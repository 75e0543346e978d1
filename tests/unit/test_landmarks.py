"""Landmark (ALT) distances for A*, on its own grid and from a coarser one, on grids drawn by hand."""

import math

import numpy as np
import pytest

from services.planner.astar import astar
from services.planner.geodesic import geodesic_distance_m
from services.planner.landmarks import Landmarks


def landmark_distances(blocked: np.ndarray, count: int) -> np.ndarray:
    """(count, blocked.size): every landmark made at once, as the planner makes them over its idle ticks."""
    landmarks = Landmarks(blocked, count)
    while not landmarks.complete:
        landmarks.add_one()
    return landmarks.distances


def _comb(teeth: int = 6) -> np.ndarray:
    """A 2D comb of walls, one cell thick in z: paths between its slots are long, the straight
    line short, so the octile heuristic is loose and the landmarks' bound tight."""
    blocked = np.zeros((4 * teeth + 1, 30, 1), bool)
    blocked[[0, -1], :, :] = blocked[:, [0, -1], :] = True
    for tooth in range(1, teeth + 1):
        x = 4 * tooth - 2
        blocked[x, (1 if tooth % 2 else 4) : (26 if tooth % 2 else 29), :] = True
    return blocked


def _length(cells) -> float:
    return sum(math.dist(a, b) for a, b in zip(cells[:-1], cells[1:]))


def test_landmark_bounds_never_exceed_the_path_and_keep_astar_shortest():
    blocked = _comb()
    landmarks = landmark_distances(blocked, 4)
    assert landmarks.shape == (4, blocked.size) and landmarks.dtype == np.float32
    start, goal = (1, 2, 0), (blocked.shape[0] - 2, 27, 0)
    true_to_goal = geodesic_distance_m(blocked, goal, 1.0).ravel()
    free = np.isfinite(true_to_goal)
    bound = np.abs(landmarks[:, free] - landmarks[:, np.ravel_multi_index(goal, blocked.shape)][:, None]).max(axis=0)
    assert np.all(bound <= true_to_goal[free] + 1e-4)  # admissible: the triangle inequality
    assert bound.mean() > 0.9 * true_to_goal[free].mean()  # and tight on the comb
    plain, guided = astar(blocked, start, goal), astar(blocked, start, goal, landmarks=landmarks)
    assert _length(guided) == pytest.approx(_length(plain))
    with pytest.raises(ValueError, match="landmarks must be"):
        astar(blocked, start, goal, landmarks=landmarks[:, :-1])


def test_a_search_guided_by_a_coarser_grids_landmarks_finds_a_free_path_near_the_shortest():
    blocked = np.repeat(np.repeat(_comb(), 2, axis=0), 2, axis=1)  # the comb at twice the resolution
    coarse = _comb()
    landmarks = landmark_distances(coarse, 4)
    start, goal = (2, 4, 0), (blocked.shape[0] - 3, 55, 0)
    guided = astar(blocked, start, goal, heuristic_weight=2.0, landmarks=landmarks, landmark_factor=2)
    assert guided is not None and not blocked[tuple(guided.T)].any()
    assert _length(guided) <= 1.1 * _length(astar(blocked, start, goal))
    with pytest.raises(ValueError, match="for a grid 1x coarser"):
        astar(blocked, start, goal, landmarks=landmarks)  # made on the coarse grid, not this one
