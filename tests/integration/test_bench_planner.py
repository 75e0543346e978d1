"""`liftnav bench planner` as a user runs it: a small run on the demo world writes the paper's
tables, results.csv with the documented columns, per-query rows and pictures, and a JSON line."""

import csv
import json
import subprocess
import sys

import pytest

from benchmarks.planner_tables import COLUMNS

pytestmark = pytest.mark.integration


def test_bench_planner_writes_tables_csv_and_pictures(tmp_path):
    out = tmp_path / "bench"
    result = subprocess.run(
        [sys.executable, "-m", "liftnav_tools.cli", "bench", "planner", "--worlds", "demo", "--profiles", "paper,fast",
         "--repeats", "1", "--pairs", "4", "--out", str(out), "--json"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Table I" in result.stdout and "Table II — Scenario B (approach)" in result.stdout
    assert "Table III — Scenario C, from where the robot stands (approach)" in result.stdout
    with open(out / "results.csv") as handle:
        reader = csv.DictReader(handle)
        assert reader.fieldnames == COLUMNS
        rows = list(reader)
    keys = {(r["world"], r["profile"], r["scenario"], r["goal_mode"]) for r in rows}
    for world in ("demo", "all"):
        for profile in ("paper", "fast"):
            for scenario, mode in (
                ("A", "position"), ("B", "approach"), ("B", "centroid"), ("C", "position"), ("C", "approach"),
            ):  # fmt: skip
                assert (world, profile, scenario, mode) in keys
    fast_a = next(r for r in rows if (r["world"], r["profile"], r["scenario"]) == ("demo", "fast", "A"))
    assert int(fast_a["queries"]) == 4 and float(fast_a["feasibility_pct"]) == 100.0
    approach = next(r for r in rows if (r["world"], r["profile"], r["goal_mode"]) == ("demo", "fast", "approach"))
    assert float(approach["success_gt_pct"]) == 100.0  # approach points never enter the margin
    from_robot = next(r for r in rows if (r["world"], r["profile"], r["scenario"]) == ("demo", "fast", "C"))
    assert int(from_robot["queries"]) >= 4 and float(from_robot["feasibility_pct"]) == 100.0
    for row in rows:  # a duration never beats the rest-to-rest bound for its length
        if row["duration_s"] not in ("", "nan"):
            assert float(row["duration_s"]) >= float(row["duration_bound_s"]) * 0.999
            assert 0.0 <= float(row["fallback_pct"]) <= 100.0
    with open(out / "queries.csv") as handle:
        queries = list(csv.DictReader(handle))
    assert len(queries) == sum(int(r["queries"]) for r in rows if r["world"] == "demo")
    for query in queries:  # a fallback is the A* profile, and says why
        fell_back = query["planner"] == "astar-seed" and query["profile"] != "astar-seed"
        assert bool(query["fallback_reason"]) == fell_back, query
    for name in ("demo-A-top.png", "demo-A-side.png", "demo-B-top.png", "demo-B-side.png", "demo-C-top.png"):
        assert (out / name).stat().st_size > 10_000, name
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["fast"]["a_feasibility_pct"] == 100.0 and "speedup_mean" in summary  # figures, not asserted
