"""`liftnav play` with drift (liftnav_tools/sim/pose_drift.py) over a real Zenoh router: the
frames and poses on the bus carry the drifted poses, and each loop the demo's camera path closes
comes as PoseCorrections whose poses are the recording's own."""

import threading

import numpy as np
import pytest

from liftnav import keys
from liftnav.bus import BusCounters, subscribe
from liftnav.messages import PoseCorrections, RGBDFrame, RobotPose
from liftnav_tools.datasets import open_dataset
from liftnav_tools.play import play
from liftnav_tools.sim.pose_drift import DriftParams
from tests.stack_fixture import running_stack, until

pytestmark = pytest.mark.integration
ROBOT = "robot1"


def test_a_drifting_play_publishes_drifted_poses_and_the_true_ones_at_loop_closures(tmp_path, demo_dataset):
    dataset = open_dataset(demo_dataset)
    true = {frame.frame_id: np.asarray(frame.world_from_camera) for frame in dataset}
    frames, poses, corrections, lock = {}, [], [], threading.Lock()

    def keep(into):
        def on(_key, message):
            with lock:
                into(message)

        return on

    with running_stack(tmp_path, ()) as stack:
        counters = BusCounters()
        subscribers = [
            subscribe(stack.session, keys.rgbd(ROBOT), RGBDFrame, keep(lambda m: frames.update({m.frame_id: m})),
                      counters),
            subscribe(stack.session, keys.pose(ROBOT), RobotPose, keep(poses.append), counters),
            subscribe(stack.session, keys.pose_corrections(ROBOT), PoseCorrections, keep(corrections.append),
                      counters),
        ]  # fmt: skip
        try:
            published = play(stack.session, dataset, robot_id=ROBOT, rate_hz=100.0, show_progress=False,
                             drift=DriftParams(percent=2.0, seed=0))  # fmt: skip
            until(lambda: len(frames) == published and len(corrections) == 2, 10, "every frame and two closures")
        finally:
            for subscriber in subscribers:
                subscriber.undeclare()
    assert published == len(dataset) == 120
    last = max(frames)
    drifted = {i: np.asarray(frames[i].world_from_camera) for i in frames}
    drift_m = [np.linalg.norm(drifted[i][:3, 3] - true[i][:3, 3]) for i in sorted(frames)]
    assert max(drift_m) > 0.03 and drift_m[0] == 0.0  # it drifts from where it starts
    np.testing.assert_allclose(np.asarray(poses[-1].world_from_base), drifted[last])  # the pose is the frame's
    closed_at = [c.corrections[-1].frame_id for c in corrections]
    assert closed_at == sorted(closed_at) and all(drift_m[i] < 1e-9 for i in closed_at)  # right again there
    for correction in (c for message in corrections for c in message.corrections):
        np.testing.assert_allclose(np.asarray(correction.world_from_camera), true[correction.frame_id], atol=1e-9)
        assert correction.stamp_ns == frames[correction.frame_id].stamp_ns
    assert counters.as_dict().get("dropped", {}) == {}
