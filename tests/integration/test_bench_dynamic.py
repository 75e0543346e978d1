"""`liftnav bench dynamic` as a user runs it, on 40 frames of a procedural world with two people
walking through: the mapper and the detector as services; with people masked out the map keeps a
small share of the ghost cells it keeps with masking off, tells the planner where the people stand,
and the picture is written."""

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.integration


def test_people_masked_out_leave_few_of_the_ghosts_they_leave_fused(tmp_path):
    out = tmp_path / "pictures"
    result = subprocess.run(
        [sys.executable, "-m", "liftnav_tools.cli", "bench", "dynamic", "--worlds", "procedural:3+people=2",
         "--frames", "40", "--missions", "0", "--out", str(out), "--log-dir", str(tmp_path / "logs"), "--json"],
        capture_output=True, text=True, timeout=400,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    masked, unmasked = json.loads(result.stdout.strip().splitlines()[-1])["worlds"]
    assert (masked["mode"], unmasked["mode"]) == ("masked", "unmasked")
    assert masked["frames_with_people_in_view"] >= 10 and masked["mapper_people"]["frames_masked"] >= 10
    assert unmasked["ghost_cells_final"] >= 500  # fused, a person stays in the map
    assert masked["ghost_cells_final"] <= 0.05 * unmasked["ghost_cells_final"], (masked, unmasked)
    assert masked["holes_final"] <= 1.1 * unmasked["holes_final"]  # masking costs the static map little
    assert masked["obstacle_lists_with_people"] >= 10 and masked["obstacle_centre_error_m_median"] < 0.15  # told
    assert unmasked["obstacle_lists_with_people"] == 0
    assert (out / "procedural-3-people-2.png").stat().st_size > 5_000
