"""Mapper, detector and lifter as real processes: one fused depth and one detections message
per frame, a registry that finds the demo world's objects, a full map for late joiners."""

import json
import os
import signal
import time

import numpy as np
import pytest

from liftnav import keys
from liftnav.bus import BusCounters, subscribe
from liftnav.map_grid import apply_slices
from liftnav.messages import Detections, FusedDepth, MapSlices, ObjectList
from liftnav_tools.datasets import open_dataset
from liftnav_tools.play import play
from liftnav_tools.sim.cache import world_service_env
from tests.stack_fixture import Collector, running_stack

pytestmark = pytest.mark.integration
ROBOT = "robot1"


def test_frames_become_depth_detections_objects_and_a_map(tmp_path, demo_dataset):
    dataset = open_dataset(demo_dataset)
    frames = [dataset[i] for i in range(0, len(dataset), 3)]
    truth = {o["label"]: o for o in json.loads((demo_dataset / "objects.json").read_text())}
    with running_stack(
        tmp_path, ("mapper", "detector", "lifter"), robot_id=ROBOT, service_env=world_service_env("demo")
    ) as stack:
        session = stack.session
        depth, detections, registry = Collector(), Collector(), Collector()
        counters = BusCounters()
        subscriptions = [
            subscribe(session, keys.fused_depth(ROBOT), FusedDepth, depth, counters),
            subscribe(session, keys.detections(ROBOT), Detections, detections, counters),
            subscribe(session, keys.objects(ROBOT), ObjectList, registry, counters),
        ]
        assert play(session, frames, robot_id=ROBOT, rate_hz=5.0, in_step_with_mapper=True, show_progress=False) == len(
            frames
        )
        depth.wait_for(len(frames), timeout_s=20)
        detections.wait_for(len(frames), timeout_s=20)
        expected_labels = {"tv", "couch", "dining table", "potted plant", "refrigerator"}
        deadline = time.monotonic() + 10
        while True:  # the lifter clusters the last observations once the stream pauses
            replies = [r.ok for r in session.get(keys.objects(ROBOT), timeout=5.0) if r.ok is not None]
            labels = {o.label for o in ObjectList.decode(replies[0].payload.to_bytes()).objects}
            if expected_labels <= labels or time.monotonic() > deadline:
                break
            time.sleep(0.2)
        tables = [
            r.ok for r in session.get(keys.objects(ROBOT) + "?label=dining table", timeout=5.0) if r.ok is not None
        ]
        maps = [r.ok for r in session.get(keys.map_slices(ROBOT), timeout=5.0) if r.ok is not None]
        for subscription in subscriptions:
            subscription.undeclare()
        stack.check_alive()
    expected_ids = sorted(f.frame_id for f in frames)
    assert sorted(m.frame_id for m in depth.items) == expected_ids
    assert sorted(m.frame_id for m in detections.items) == expected_ids
    assert counters.dropped.total() == 0
    assert registry.items, "the lifter published no registry"

    objects = ObjectList.decode(replies[0].payload.to_bytes()).objects
    print("lifted:", [(o.id, o.label, o.observations, np.round(o.centroid_world_m, 2).tolist()) for o in objects])
    for label in ("tv", "couch", "dining table", "potted plant", "refrigerator"):
        instances = [o for o in objects if o.label == label]
        assert instances, f"no {label} lifted"
        instance = max(instances, key=lambda o: o.observations)  # as the gateway picks
        assert np.linalg.norm(np.asarray(instance.centroid_world_m) - truth[label]["centroid"]) < 0.5, label
    assert {o.label for o in ObjectList.decode(tables[0].payload.to_bytes()).objects} == {"dining table"}

    robot_map = apply_slices(None, MapSlices.decode(maps[0].payload.to_bytes()))
    tv_front = np.array([3.0, 4.95, 1.35])  # the tv's face and the wall behind it
    cell = np.floor((tv_front - robot_map.origin_world_m) / robot_map.cell_size_m).astype(int)
    assert robot_map.states[tuple(cell)] == MapSlices.OCCUPIED
    room_middle = np.array([3.0, 3.9, 1.35])
    cell = np.floor((room_middle - robot_map.origin_world_m) / robot_map.cell_size_m).astype(int)
    assert robot_map.states[tuple(cell)] == MapSlices.FREE


def registry_of(session) -> list:
    replies = [r.ok for r in session.get(keys.objects(ROBOT), timeout=5.0) if r.ok is not None]
    assert len(replies) == 1
    return ObjectList.decode(replies[0].payload.to_bytes()).objects


def test_a_killed_lifter_restarts_with_every_committed_instance(tmp_path, demo_dataset):
    dataset = open_dataset(demo_dataset)
    frames = [dataset[i] for i in range(0, len(dataset), 3)]
    with running_stack(
        tmp_path,
        ("mapper", "detector", "lifter"),
        robot_id=ROBOT,
        service_env=world_service_env("demo"),
        state_dir=tmp_path / "state",
    ) as stack:
        play(stack.session, frames, robot_id=ROBOT, rate_hz=5.0, in_step_with_mapper=True, show_progress=False)
        deadline, before = time.monotonic() + 10, []
        while time.monotonic() < deadline:  # until the lifter has clustered the last observations
            current = registry_of(stack.session)
            if current and current == before:
                break
            before = current
            time.sleep(1.0)
        os.killpg(stack.processes["lifter"].pid, signal.SIGKILL)
        stack.processes["lifter"].wait()
        stack.restart("lifter")
        after = registry_of(stack.session)
    assert len(before) >= 5
    assert after == before  # ids, labels, centroids, extents, counts: all of it
