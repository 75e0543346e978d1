"""`liftnav up --with NAME` adds an on-demand service to the stack it supervises; a name that is not
one is refused with a sentence that lists them, before anything starts."""

import subprocess
import sys


def test_with_takes_only_the_on_demand_services():
    run = subprocess.run([sys.executable, "-m", "liftnav_tools.cli", "up", "--with", "planner", "--with", "splatter"],
                         capture_output=True, text=True, timeout=60)  # fmt: skip
    assert run.returncode == 1
    assert "--with takes the on-demand services (ros2bridge, splatter), not planner" in run.stderr
