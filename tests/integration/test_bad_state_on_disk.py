"""Bad state on disk never stops the stack: the mapper, the lifter and the navigator as real
processes, started on a state folder whose newest map snapshot is truncated (with an intact one
before it), whose registry is not a database and whose goal store holds garbage. Each comes up,
says which file it moved aside, counts it in its status and serves."""

import json
import threading

import numpy as np
import pytest

from liftnav_tools.datasets import open_dataset
from liftnav_tools.play import play
from liftnav_tools.sim.cache import world_service_env
from tests.stack_fixture import running_stack, statuses

pytestmark = pytest.mark.integration
ROBOT = "robot1"
SERVICES = ("mapper", "lifter", "navigator", "gateway")


def test_damaged_snapshot_registry_and_goal_store_are_set_aside_and_the_stack_serves(tmp_path, demo_dataset):
    state = tmp_path / "state"
    env = {"mapper": {"MAPPER_SNAPSHOT_INTERVAL_S": "0"}} | world_service_env("demo")
    frames = [open_dataset(demo_dataset)[i] for i in range(0, 30, 3)]
    # A first run leaves good state: a snapshot on request and at shutdown, a registry, goal records.
    with running_stack(tmp_path / "first", SERVICES, robot_id=ROBOT, state_dir=state, service_env=env) as stack:
        player = threading.Thread(target=play, args=(stack.session, frames), kwargs=dict(robot_id=ROBOT, rate_hz=10.0))
        player.start()
        player.join()
        with stack.client(timeout=30.0) as client:
            assert client.post(f"/v1/robots/{ROBOT}/map/snapshot").status_code == 200
    snapshots = sorted((state / f"mapper-{ROBOT}").glob("snapshot-*"), key=lambda p: int(p.name.split("-")[1]))
    assert len(snapshots) == 2, snapshots
    newest_version = json.loads((snapshots[-1] / "meta.json").read_text())["map_version"]
    tsdf = snapshots[-1] / "tsdf.npz"
    tsdf.write_bytes(tsdf.read_bytes()[: tsdf.stat().st_size // 2])  # the newest truncated
    (state / f"registry-{ROBOT}.sqlite").write_bytes(b"not a database" * 500)
    (state / "goals.sqlite").write_bytes(b"\x00garbage" * 500)
    for companion in state.glob("*.sqlite-*"):
        companion.unlink()

    with running_stack(tmp_path / "second", SERVICES, robot_id=ROBOT, state_dir=state, service_env=env) as stack:
        counted = statuses(stack.session)
        assert counted["mapper"]["snapshots_set_aside"] == 1
        assert f"resumed the map from {snapshots[0]}" in stack.log_tail("mapper", lines=200)  # the one before
        assert counted["mapper"]["map_version"] > newest_version  # and versions never go back
        assert counted["lifter"]["registry_files_set_aside"] == 1
        assert counted["navigator"]["goal_store_set_aside"].startswith(str(state / "goals.sqlite.corrupt-"))
        for name, what in (("mapper", "map snapshot"), ("lifter", "object registry"), ("navigator", "goal store")):
            assert f"the {what} " in stack.log_tail(name, lines=200) and "moved it aside" in stack.log_tail(name, 200)
        pose = frames[-1].world_from_camera
        play(stack.session, frames[-3:], robot_id=ROBOT, rate_hz=10.0, in_step_with_mapper=True, show_progress=False)
        with stack.client(timeout=30.0) as client:
            robot = client.get(f"/v1/robots/{ROBOT}").json()
            np.testing.assert_allclose(robot["position"], np.asarray(pose)[:3, 3])
            assert client.get(f"/v1/robots/{ROBOT}/goals").json() == []  # the empty store serves
        stack.check_alive()
    assert len(list(state.glob("*.corrupt-*"))) == 2 and len(list((state / f"mapper-{ROBOT}").glob("*.corrupt-*"))) == 1
