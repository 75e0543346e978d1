"""`liftnav sim robot` as its own process on the bus: it publishes RGB-D (with instance ids) and
its pose at its rate, flies a trajectory published for it to the trajectory's end, and its
ground-truth monitor and status say where it is and how close it came to the world."""

import json
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from liftnav import keys
from liftnav.bus import ZenohSettings, open_session, put
from liftnav.images import decode_uint16_png
from liftnav.messages import ArrayBlob, RGBDFrame, RobotPose, Trajectory
from liftnav_tools.evaluation import SurfaceDistance
from liftnav_tools.sim.robot import start_position
from liftnav_tools.sim.worlds import build_world
from liftnav_tools.stack import free_tcp_ports
from tests.stack_fixture import until

pytestmark = pytest.mark.integration
ROBOT = "simbot"


def clear_direction(world, start: np.ndarray, length_m: float) -> np.ndarray:
    """The horizontal direction from start with the most clearance along length_m (GT mesh)."""
    vertices, triangles, _ = world.mesh_arrays()
    surface = SurfaceDistance(vertices, triangles)
    best, best_clearance = None, -1.0
    for angle in np.linspace(0, 2 * np.pi, 16, endpoint=False):
        direction = np.array([np.cos(angle), np.sin(angle), 0.0])
        clearance = surface(start + np.linspace(0, length_m, 20)[:, None] * direction).min()
        if clearance > best_clearance:
            best, best_clearance = direction, clearance
    assert best_clearance > 0.3, "the demo world's first station has no clear direction"
    return best


def test_the_simulated_robot_publishes_what_it_sees_and_flies_its_trajectory():
    world = build_world("demo")
    start = start_position(world)
    port = free_tcp_ports(1)[0]
    session = open_session(ZenohSettings(listen=[f"tcp/127.0.0.1:{port}"]))
    frames, poses = [], []
    lock = threading.Lock()

    def on_frame(sample):
        with lock:
            frames.append(RGBDFrame.decode(sample.payload.to_bytes()))

    def on_pose(sample):
        with lock:
            poses.append((time.monotonic(), RobotPose.decode(sample.payload.to_bytes())))

    subscribers = [
        session.declare_subscriber(keys.rgbd(ROBOT), on_frame),
        session.declare_subscriber(keys.pose(ROBOT), on_pose),
    ]
    process = subprocess.Popen(
        [sys.executable, "-m", "liftnav_tools.cli", "sim", "robot", "--world", "demo", "--robot", ROBOT,
         "--look-around-turns", "0.25", "--seconds", "25", "--connect", f"tcp/127.0.0.1:{port}"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:

        def status():
            for reply in session.get(keys.status("sim-robot", "*"), timeout=5.0):
                if reply.ok is not None:
                    return json.loads(reply.ok.payload.to_bytes())
            return None

        until(lambda: (status() or {}).get("mode") == "idle", 60, "the look-around done")
        with lock:
            frame = frames[-1]
            here = np.asarray(poses[-1][1].world_from_base)[:3, 3]
            yaws = [np.arctan2(*np.asarray(p.world_from_base)[1::-1, 0]) for _, p in poses]
        np.testing.assert_allclose(here, start + [0.0, 0.0, 0.3], atol=0.01)  # turns in place, rising 0.3 m
        assert np.ptp(np.unwrap(yaws)) > np.pi / 2
        start = here
        depth_m = decode_uint16_png(frame.depth_png) / frame.depth_scale_per_m
        assert depth_m.shape == (240, 320) and (depth_m > 0).mean() > 0.9
        assert set(np.unique(decode_uint16_png(frame.instance_png))) - {0} <= set(frame.instance_labels)
        # a 0.8 m flight along the clearest direction, timed as the planner times a straight line
        goal = start + 0.8 * clear_direction(world, start, 0.9)
        times = np.linspace(0.0, 2.0 * np.sqrt(0.8), 40)
        s = np.where(times <= times[-1] / 2, 0.5 * times**2, 0.8 - 0.5 * (times[-1] - times) ** 2)  # a_max 1
        points = start + (s / 0.8)[:, None] * (goal - start)
        trajectory = Trajectory(
            robot_id=ROBOT, goal_id="g1", planner="test",
            points_world_m=ArrayBlob.from_array(points), times_s=ArrayBlob.from_array(times),
        )  # fmt: skip
        put(session, keys.trajectory(ROBOT), trajectory.encode())
        sent = time.monotonic()
        time.sleep(times[-1] + 2.0)
        with lock:
            flown = np.array([np.asarray(p.world_from_base)[:3, 3] for t, p in poses if t > sent])
            stamps_s = np.array([p.stamp_ns / 1e9 for t, p in poses if t > sent])
        assert np.linalg.norm(flown[-1] - goal) < 0.02, f"ended {np.linalg.norm(flown[-1] - goal):.3f} m from the end"
        speeds = np.linalg.norm(np.diff(flown, axis=0), axis=1) / np.diff(stamps_s)
        assert speeds.max() < 1.05  # v_max, between two poses by their stamps
        final = status()
        assert final["mode"] == "idle" and final["trajectories_received"] == 1
        assert final["gt_collisions"] == 0 and final["gt_closest_approach_m"] > 0.1
    finally:
        process.send_signal(2)
        out, err = process.communicate(timeout=30)
        for subscriber in subscribers:
            subscriber.undeclare()
        session.close()
    assert process.returncode == 0, err[-2000:]
    assert json.loads(out.strip().splitlines()[-1])["frames_published"] > 20
