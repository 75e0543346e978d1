"""`liftnav bench scale` as a user runs it, small: one world's mapper and planner row, a fleet of two
robots streaming under one local stack, one planner against two shards; a JSON line of it all."""

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.integration


def test_bench_scale_prints_the_world_row_the_fleet_and_the_planner_shards(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "liftnav_tools.cli", "bench", "scale", "--worlds", "demo", "--pairs", "3",
         "--min-pair-distance-m", "2", "--fleet-robots", "2", "--fleet-s", "22", "--replica-robots", "2",
         "--replica-queries", "2", "--log-dir", str(tmp_path / "logs"), "--out", "", "--json"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    assert "| demo | 120 |" in result.stdout and "planners: 2 serving 2 robots" in result.stdout
    figures = json.loads(result.stdout.strip().splitlines()[-1])
    row = figures["worlds"]["demo"]
    assert row["fps"] > 0 and row["grid_update_ms_p50_p95"] is not None and row["full_map_mb"] > 0
    assert row["late_joiner_ms_p50_max"] is not None  # the demo's 120 frames stream for more than a second
    assert row["pairs"] == 3 and row["failures"] == 0 and row["success_gt_pct"] == 100.0
    fleet = figures["fleet"]
    assert sorted(fleet["per_robot"]) == ["robot1", "robot2"]
    for robot in fleet["per_robot"].values():
        assert robot["frames_integrated"] > 50 and robot["cpu_cores"] > 0 and robot["rss_mb"] > 100
    assert fleet["goals"] >= 2 and fleet["goal_statuses"] == {"201": fleet["goals"]}
    for count in ("1", "2"):
        assert figures["replicas"][count]["queries"] == 4 and figures["replicas"][count]["failed"] == {}
