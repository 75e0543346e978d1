"""The mapper as a real process: bad frames are dropped and counted, a killed mapper resumes its map."""

import json
import os
import signal
import time

import numpy as np
import pytest

from liftnav import keys, wire
from liftnav.bus import declare_publisher
from liftnav.images import encode_png
from liftnav.map_grid import apply_slices
from liftnav.messages import FusedDepth, MapSlices
from liftnav_tools.datasets import open_dataset
from liftnav_tools.play import frame_message, play
from liftnav_tools.sim.cache import world_service_env
from tests.stack_fixture import running_stack

pytestmark = pytest.mark.integration
ROBOT = "robot1"


def status(session) -> dict:
    replies = [r.ok for r in session.get(keys.status("mapper", "*"), timeout=3.0) if r.ok is not None]
    assert len(replies) == 1
    return json.loads(replies[0].payload.to_bytes())


def full_map(session):
    replies = [r.ok for r in session.get(keys.map_slices(ROBOT), timeout=5.0) if r.ok is not None]
    assert len(replies) == 1
    return apply_slices(None, MapSlices.decode(replies[0].payload.to_bytes()))


def wait_handled(session, count: int, timeout_s: float = 20.0) -> dict:
    """Status once the mapper has integrated or, when behind, coalesced (dropped) count frames."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        current = status(session)
        if current["frames_integrated"] + current["frames_coalesced"] >= count:
            return current
        time.sleep(0.1)
    pytest.fail(f"the mapper integrated {current['frames_integrated']} of {count} frames")


def bad_frames(frame) -> list[bytes]:
    good = frame_message(frame, ROBOT, 1)
    small = np.zeros((48, 64), np.uint16)
    _, body = wire.unpack(good.encode())
    body["world_from_camera"][0][3] = float("nan")
    blobs: list[bytes] = []
    header = {"schema": good.SCHEMA, "body": wire._extract(body, blobs), "blob_sizes": [len(b) for b in blobs]}
    header_bytes = json.dumps(header).encode()  # NaN allowed here: a sender that does not check
    non_finite = b"".join([wire._PREFIX.pack(wire.MAGIC, len(header_bytes)), header_bytes, *blobs])
    return [
        good.model_copy(update={"depth_png": encode_png(small)}).encode(),  # wrong size
        good.model_copy(update={"depth_png": encode_png(small.astype(np.uint8))}).encode(),  # wrong dtype
        good.model_copy(update={"depth_png": b""}).encode(),  # missing depth image
        good.model_copy(update={"color": b""}).encode(),  # missing colour image
        non_finite,  # non-finite pose
        good.encode()[:-100],  # truncated payload
    ]


def test_bad_frames_are_dropped_and_counted_and_the_mapper_keeps_mapping(tmp_path, demo_dataset):
    frame = open_dataset(demo_dataset)[10]
    with running_stack(tmp_path, ("mapper",), robot_id=ROBOT, service_env=world_service_env("demo")) as stack:
        # BLOCK: the test counts every message, so none may be dropped under load (the default drops).
        publisher = declare_publisher(stack.session, keys.rgbd(ROBOT))
        for payload in bad_frames(frame):
            publisher.put(payload)
        publisher.put(frame_message(frame, ROBOT, 2).encode())
        after = wait_handled(stack.session, 1)
        on_request = [r for r in stack.session.get(keys.fused_depth(ROBOT) + "?frame_id=10", timeout=5.0)]
        unknown = [r for r in stack.session.get(keys.fused_depth(ROBOT) + "?frame_id=9999", timeout=5.0)]
        stack.check_alive()
    fused = FusedDepth.decode(on_request[0].ok.payload.to_bytes())
    assert fused.frame_id == 10 and (fused.depth_m.to_array() > 0).mean() > 0.9
    assert unknown[0].err is not None and "9999" in unknown[0].err.payload.to_string()
    assert after["dropped"] == {keys.rgbd(ROBOT): 6}
    assert after["frames_integrated"] == 1


def test_a_killed_mapper_resumes_its_map_from_the_snapshot(tmp_path, demo_dataset):
    dataset = open_dataset(demo_dataset)
    frames = [dataset[i] for i in range(0, len(dataset), 8)]
    with running_stack(
        tmp_path, ("mapper",), robot_id=ROBOT, service_env=world_service_env("demo"), state_dir=tmp_path / "state"
    ) as stack:
        play(stack.session, frames, robot_id=ROBOT, rate_hz=10.0, in_step_with_mapper=True, show_progress=False)
        integrated = wait_handled(stack.session, len(frames))["frames_integrated"]
        before = full_map(stack.session)
        saved = [r.ok for r in stack.session.get(keys.map_snapshot(ROBOT), timeout=20.0) if r.ok is not None]
        assert saved and "snapshot-" in saved[0].payload.to_string()
        os.killpg(stack.processes["mapper"].pid, signal.SIGKILL)
        stack.processes["mapper"].wait()
        stack.restart("mapper")
        after = full_map(stack.session)
        assert status(stack.session)["frames_integrated"] == integrated
    assert (before.states != MapSlices.UNKNOWN).sum() > 100_000
    np.testing.assert_array_equal(after.states, before.states)
    np.testing.assert_allclose(after.distance_m, before.distance_m)
    assert after.version >= before.version


def test_published_patches_assemble_into_the_full_map_a_late_joiner_gets(tmp_path, demo_dataset):
    """A follower that applies every publication (patches of what changed, grids that grew) holds
    the map the full-map query answers, though most publications carry a part of it."""
    dataset = open_dataset(demo_dataset)
    frames = [dataset[i] for i in range(0, len(dataset), 2)]
    published: list[MapSlices] = []
    with running_stack(tmp_path, ("mapper",), robot_id=ROBOT, service_env=world_service_env("demo")) as stack:
        subscriber = stack.session.declare_subscriber(
            keys.map_slices(ROBOT), lambda sample: published.append(MapSlices.decode(sample.payload.to_bytes()))
        )
        try:
            play(stack.session, frames, robot_id=ROBOT, rate_hz=10.0, show_progress=False)  # 2 Hz publications
            wait_handled(stack.session, len(frames))
            deadline = time.monotonic() + 30.0
            while True:  # a late joiner's map, and the publications up to its version; the map may still
                late = full_map(stack.session)  # change after (what the last frames' rays saw through)
                while time.monotonic() < deadline and (not published or published[-1].map_version < late.version):
                    time.sleep(0.1)
                if full_map(stack.session).version == late.version or time.monotonic() > deadline:
                    break  # nothing changed since: the last publication is of this version
        finally:
            subscriber.undeclare()
    followed = None
    for message in (m for m in published if m.map_version <= late.version):
        followed = apply_slices(followed, message)
        assert followed is not None, "a publication could not be applied to the map followed so far"
    assert followed.version == late.version
    np.testing.assert_array_equal(followed.states, late.states)
    np.testing.assert_allclose(followed.distance_m, late.distance_m)
    patches = [m for m in published if not m.full]
    assert len(patches) >= 3
    assert any(m.slices.to_array().size < np.prod(m.shape_xyz) for m in patches)  # a part of the map
    assert any(a.shape_xyz != b.shape_xyz for a, b in zip(published, published[1:]) if not b.full)  # a grid grew


def test_a_full_keyframe_store_thins_its_older_half_and_says_so(tmp_path, demo_dataset):
    frames = list(open_dataset(demo_dataset))[:40]
    env = world_service_env("demo")
    env["mapper"]["MAPPER_KEYFRAMES_MAX"] = "6"
    with running_stack(tmp_path, ("mapper",), robot_id=ROBOT, service_env=env) as stack:
        play(stack.session, frames, robot_id=ROBOT, rate_hz=10.0, in_step_with_mapper=True, show_progress=False)
        after = wait_handled(stack.session, len(frames))
        log_tail = stack.log_tail("mapper", lines=60)
    assert after["keyframes"] <= 6 and after["keyframes_thinned"] > 0, after
    assert "the keyframe store is full (MAPPER_KEYFRAMES_MAX=6)" in log_tail
