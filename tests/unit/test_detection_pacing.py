"""The detector's rate budget (DETECTOR_MAX_RATE_HZ) on a clock the test steps: each robot's
newest frame, at most max_rate_hz a second, the frames between skipped and counted."""

import numpy as np

from liftnav.messages import CameraIntrinsics, RGBDFrame
from services.detector.pacing import RatePacer
from tests.unit.test_supervision import SteppedClock

CAMERA = CameraIntrinsics(width_px=4, height_px=4, fx_px=2, fy_px=2, cx_px=2, cy_px=2)


def frame(robot_id: str, frame_id: int) -> RGBDFrame:
    return RGBDFrame(
        robot_id=robot_id,
        frame_id=frame_id,
        stamp_ns=frame_id,
        world_from_camera=np.eye(4).tolist(),
        intrinsics=CAMERA,
        color_encoding="png",
        color=b"",
        depth_png=b"",
        depth_scale_per_m=1000.0,
    )


def test_a_budget_detects_each_robots_newest_frame_at_its_rate():
    clock = SteppedClock(0.0)
    pacer = RatePacer(max_rate_hz=4.0, clock=clock)
    detected = []
    for n in range(32):  # one second of 32 Hz frames from robot a, 8 Hz from robot b
        pacer.offer(frame("a", n))
        if n % 4 == 0:
            pacer.offer(frame("b", n))
        detected += [(f.robot_id, f.frame_id) for f in pacer.due()]
        clock.now_s += 1 / 32
    a = [n for robot, n in detected if robot == "a"]
    b = [n for robot, n in detected if robot == "b"]
    assert a == [0, 8, 16, 24] and b == [0, 8, 16, 24]  # every 0.25 s, the newest of each
    assert pacer.skipped == (32 - 4 - 1) + (8 - 4 - 1)  # replaced while waiting (the last ones still held)
    assert pacer.holding
    assert pacer.rate_hz() == {"a": 0.4, "b": 0.4}  # 4 detections over the 10 s window


def test_without_a_budget_every_frame_is_detected_in_order():
    pacer = RatePacer(max_rate_hz=None, clock=SteppedClock(0.0))
    detected = []
    for n in range(10):
        pacer.offer(frame("a", n))
        detected += [f.frame_id for f in pacer.due()]
    assert detected == list(range(10)) and pacer.skipped == 0 and not pacer.holding
