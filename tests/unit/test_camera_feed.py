"""The dashboard's camera feed on a real bus: nothing until a robot streams, then its newest
frame; a malformed one counted and not shown; a robot nobody asks for let go of."""

import time

import numpy as np

from liftnav import keys
from liftnav.bus import BusCounters, ZenohSettings, open_session
from liftnav.images import encode_png
from liftnav.messages import CameraIntrinsics, RGBDFrame
from services.gateway.camera import CameraFeed
from tests.stack_fixture import until


def frame(frame_id: int) -> bytes:
    color = np.full((24, 32, 3), frame_id, np.uint8)
    return RGBDFrame(
        robot_id="robot1", frame_id=frame_id, stamp_ns=frame_id, world_from_camera=np.eye(4).tolist(),
        intrinsics=CameraIntrinsics.pinhole(32, 24, 1.2), color_encoding="png", color=encode_png(color),
        depth_png=encode_png(np.zeros((24, 32), np.uint16)), depth_scale_per_m=1000.0,
    ).encode()  # fmt: skip


def test_the_newest_frame_of_a_watched_robot_and_none_of_one_let_go_of():
    session = open_session(ZenohSettings())
    counters = BusCounters()
    feed = CameraFeed(session, counters, idle_s=0.2)
    dropped = lambda: counters.as_dict()["dropped"].get(keys.rgbd("robot1"), 0)  # noqa: E731
    try:
        assert feed.latest("robot1") is None  # nothing streams: watched from now on
        for frame_id in (1, 2):
            session.put(keys.rgbd("robot1"), frame(frame_id))
        newest = until(lambda: (seen := feed.latest("robot1")) and seen[0].frame_id == 2 and seen, 5, "frame 2")
        assert newest[1] >= 0 and newest[0].color_encoding == "png"
        session.put(keys.rgbd("robot1"), b"not a frame")
        until(lambda: feed.latest("robot1") is None, 5, "the malformed frame, not shown")
        assert dropped() == 1 and feed.latest("robot1") is None and dropped() == 1  # counted once
        time.sleep(0.3)  # past idle_s: asking for another robot lets robot1 go
        assert feed.latest("robot2") is None
        session.put(keys.rgbd("robot1"), frame(3))  # while nobody subscribes to robot1
        assert feed.latest("robot1") is None  # watched anew: frame 3 came before, nothing since
    finally:
        feed.close()
        session.close()
