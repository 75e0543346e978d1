import math

import numpy as np
import pytest

from services.planner.astar import SearchTimeout, astar

# A hand-drawn 2D maze, one cell thick in z: '#' blocked, '.' free.
MAZE = """
#########
#S..#...#
#.#.#.#.#
#.#...#G#
#########
"""


def parse(drawing: str):
    rows = [r for r in drawing.strip().splitlines()]
    grid = np.array([[c == "#" for c in row] for row in rows])
    start = tuple(np.argwhere(np.array([[c == "S" for c in r] for r in rows]))[0])
    goal = tuple(np.argwhere(np.array([[c == "G" for c in r] for r in rows]))[0])
    return grid[:, :, None], (*start, 0), (*goal, 0)


def test_path_through_a_hand_drawn_maze_is_shortest_and_free():
    blocked, start, goal = parse(MAZE)
    path = [tuple(int(c) for c in cell) for cell in astar(blocked, start, goal)]
    assert path[0] == start and path[-1] == goal
    for a, b in zip(path[:-1], path[1:]):
        assert max(abs(i - j) for i, j in zip(a, b)) == 1  # 26-connected steps
        assert not blocked[b]
    length = sum(math.dist(a, b) for a, b in zip(path[:-1], path[1:]))
    # S(1,1) (1,2) (2,3) (3,4) (2,5) (1,6) (2,7) G(3,7): 2 straight steps and 5 diagonals.
    assert length == pytest.approx(2 + 5 * math.sqrt(2))


def test_diagonal_shortcut_in_open_3d_space():
    blocked = np.zeros((5, 5, 5), bool)
    path = astar(blocked, (0, 0, 0), (4, 4, 4))
    assert len(path) == 5  # four sqrt(3) steps


def test_no_path_when_a_wall_separates_start_and_goal():
    blocked = np.zeros((7, 7, 3), bool)
    blocked[3, :, :] = True
    assert astar(blocked, (0, 0, 1), (6, 6, 1)) is None


def test_blocked_endpoints_and_out_of_grid():
    blocked = np.zeros((4, 4, 4), bool)
    blocked[0, 0, 0] = True
    assert astar(blocked, (0, 0, 0), (3, 3, 3)) is None
    with pytest.raises(ValueError, match="outside the grid"):
        astar(blocked, (1, 1, 1), (9, 0, 0))


def test_time_budget_is_honoured():
    blocked = np.zeros((60, 60, 60), bool)
    blocked[30, :, :] = True  # no way through: the search would expand everything
    with pytest.raises(SearchTimeout):
        astar(blocked, (0, 0, 0), (59, 59, 59), deadline_s=0.0)


def test_a_corridor_confines_the_search_and_one_without_the_passage_holds_no_path():
    """Two rooms joined by a one-cell doorway: a corridor of coarse cells (4x) over the doorway
    finds the way through it and stays inside; one around the other half of the wall finds none."""
    blocked = np.zeros((40, 40, 4), bool)
    blocked[20, :, :] = True
    blocked[20, 33, 1] = False  # the doorway
    corridor = np.zeros((10, 10, 1), bool)
    corridor[:, 6:10, :] = True  # coarse rows 6-9: fine y 24-39
    path = astar(blocked, (2, 30, 1), (37, 30, 1), corridor=corridor, corridor_factor=4)
    assert path is not None and (20, 33, 1) in {tuple(int(c) for c in cell) for cell in path}
    assert np.all(corridor[path[:, 0] // 4, path[:, 1] // 4, path[:, 2] // 4])
    elsewhere = np.zeros_like(corridor)
    elsewhere[:, 0:5, :] = True
    assert astar(blocked, (2, 10, 1), (37, 10, 1), corridor=elsewhere, corridor_factor=4) is None
    assert astar(blocked, (2, 10, 1), (37, 10, 1)) is not None  # through the doorway, outside that corridor
    with pytest.raises(ValueError, match="does not cover"):
        astar(blocked, (2, 10, 1), (37, 10, 1), corridor=np.ones((5, 5, 1), bool), corridor_factor=4)


def test_the_deadline_is_read_inside_the_search_and_ends_it_soon_after():
    """The clock is read every few thousand expansions inside the compiled loop: a budget of
    50 ms on a search of millions of cells ends well within a second (a search restarted in rounds
    of 4x would end seconds late)."""
    import time

    blocked = np.zeros((160, 160, 160), bool)
    blocked[80, :, :] = True
    astar(np.zeros((3, 3, 3), bool), (0, 0, 0), (2, 2, 2))  # compiled before the clock starts
    started = time.monotonic()
    with pytest.raises(SearchTimeout):
        astar(blocked, (0, 0, 0), (159, 159, 159), deadline_s=started + 0.05)
    assert time.monotonic() - started < 1.0


def test_grids_of_nearby_sizes_share_faulted_work_arrays_and_search_the_same():
    from services.planner import astar as module

    module.reserve(50 * 40 * 30)
    workspace = module._workspace(50 * 40 * 30)
    assert workspace.faulted == 50 * 40 * 30
    assert module._workspace(52 * 40 * 30) is workspace  # a map that grew a little: the same arrays
    blocked = np.zeros((50, 40, 30), bool)
    blocked[25, :, :20] = True
    grown = np.zeros((52, 40, 30), bool)
    grown[:50] = blocked
    path, path_grown = astar(blocked, (0, 0, 0), (49, 39, 0)), astar(grown, (0, 0, 0), (49, 39, 0))
    np.testing.assert_array_equal(path, path_grown)
