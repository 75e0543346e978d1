"""The mapper bounds `liftnav up --dataset` takes from a recording: the box its depth reaches, on
a floor larger than the default -10..10 m bounds (a rendered procedural floor, exported in the
Replica layout and read back as any dataset is), and the sentence it prints."""

import json

import numpy as np

from liftnav_tools.cli import build_parser
from liftnav_tools.datasets import open_dataset
from liftnav_tools.datasets.extent import MARGIN_M, depth_extent_m
from liftnav_tools.sim.cache import rendered_world
from liftnav_tools.sim.worlds import build_world

FLOOR = "procedural-floor:1:24x15"


def test_the_extent_of_a_floor_holds_its_walls_and_little_more(monkeypatch, capsys):
    world = build_world(FLOOR)
    dataset_dir = rendered_world(world, n_frames=160)  # 160 of its frames: a few at every station
    low, high = depth_extent_m(open_dataset(dataset_dir, up_axis="z"), depth_max_m=6.0)
    size = np.asarray(world.size_m)
    assert np.all(low <= [0.0, 0.0, 0.0]) and np.all(high >= size - [0.0, 0.0, 0.05])  # every outer wall seen
    assert np.all(low >= -0.1 - MARGIN_M - 0.05) and np.all(high <= size + 0.1 + MARGIN_M + 0.05)
    assert high[0] > 20.0  # beyond the mapper's default bounds, which would have cut it

    from liftnav_tools.commands.up import _dataset_service_env

    monkeypatch.delenv("MAPPER_BOUNDS_MIN_M", raising=False)
    monkeypatch.delenv("MAPPER_BOUNDS_MAX_M", raising=False)
    args = build_parser().parse_args(["up", "--dataset", str(dataset_dir), "--up-axis", "z"])
    env = _dataset_service_env(args, "robot1", dataset_dir)
    assert np.allclose(json.loads(env["mapper"]["MAPPER_BOUNDS_MAX_M"]), np.round(high, 2))
    assert "robot1: mapper bounds from the data's depth" in capsys.readouterr().out
    monkeypatch.setenv("MAPPER_BOUNDS_MIN_M", "[-1, -1, -1]")
    assert _dataset_service_env(args, "robot1", dataset_dir) == {}
    assert "as set" in capsys.readouterr().out
