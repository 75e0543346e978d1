"""`liftnav bench soak` as a user runs it, 42 s of it: a reconnecting replay, steady goals
and the four disk faults on their schedule; none lost, no unclean 5xx, every fault survived with
its log line, no phantoms, the samples and the picture written."""

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.integration


def test_a_short_soak_survives_its_faults(tmp_path):
    out = tmp_path / "soak"
    result = subprocess.run(
        [sys.executable, "-m", "liftnav_tools.cli", "bench", "soak", "--minutes", "0.7", "--reconnects", "2",
         "--fault-s", "3", "--snapshot-interval-s", "3", "--goal-rate-hz", "2", "--out-dir", str(out), "--json"],
        capture_output=True, text=True, timeout=400,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    figures = json.loads(result.stdout.strip().splitlines()[-1])
    print("\n".join(line for line in result.stdout.splitlines() if not line.startswith("{")))
    assert figures["replays_ok"] == 2 and figures["goals"] >= 55
    assert figures["lost"] == 0 and figures["unclean_5xx"] == 0, figures["status_counts"]
    assert figures["phantoms_at_end"] == [] and figures["map_version_regressions"] == 0
    assert figures["registry_same_as_after_first_replay_since_reset"]
    for fault in figures["faults"]:
        if fault["skipped"]:
            assert "could not mount a tmpfs" in fault["skipped"], fault  # not root here: only those two
            continue
        assert fault["log_lines"], f"no log line for {fault['name']}"
        assert fault["recovered_after_clear_s"] is not None, f"goals never succeeded again after {fault['name']}"
    lifter_kills = sum(1 for f in figures["faults"] if f["name"].endswith("lifter killed") and not f["skipped"])
    assert figures["restarts"]["mapper"] == 1 and figures["restarts"]["lifter"] == lifter_kills
    assert (out / "samples.csv").stat().st_size > 0 and (out / "soak-memory.png").stat().st_size > 10_000
