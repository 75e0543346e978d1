"""The simulated robot with drift (SimRobotSettings.drift, liftnav_tools/sim/pose_drift.py): its
frames and pose carry the drifted pose, a trajectory is flown where the drift at its receipt
puts it in the world, and flying out and back closes a loop whose corrections are the camera's
true poses."""

import numpy as np

from liftnav.messages import ArrayBlob, Trajectory
from liftnav_tools.sim.pose_drift import DriftParams
from liftnav_tools.sim.robot import SimRobot, SimRobotSettings
from liftnav_tools.sim.worlds import build_world


def _line(a, b, speed_mps: float = 0.5) -> Trajectory:
    points = np.linspace(a, b, 41)
    times = np.linspace(0.0, float(np.linalg.norm(np.subtract(b, a))) / speed_mps, 41)
    return Trajectory(robot_id="robot1", goal_id="g", planner="test", points_world_m=ArrayBlob.from_array(points),
                      times_s=ArrayBlob.from_array(times))  # fmt: skip


def _fly(robot: SimRobot, seconds: float, true_poses: dict) -> None:
    for _ in range(int(seconds * 10)):
        frame_id = robot.frames_published
        true_poses[frame_id] = robot.body.world_from_camera(robot.settings.camera_pitch_rad)
        frame, pose = robot.frame(frame_id * 10**8)
        robot.frames_published += 1
        robot.advance(0.1)
        assert frame.frame_id == frame_id and pose.stamp_ns == frame.stamp_ns


def test_a_drifting_robot_reports_drifted_poses_flies_in_its_frame_and_closes_its_loop():
    settings = SimRobotSettings(look_around_turns=0.0, drift=DriftParams(percent=5.0, seed=0), width_px=80,
                                height_px=60)  # fmt: skip
    robot, true_poses = SimRobot(build_world("demo"), settings), {}
    start = robot.body.position_m.copy()
    far = start + [2.0, 0.0, 0.0]
    robot.on_trajectory("", _line(start, far))
    _fly(robot, 6.0, true_poses)
    frame, pose = robot.frame(10**12)
    true_camera = robot.body.world_from_camera(settings.camera_pitch_rad)
    off_m = np.linalg.norm(np.asarray(frame.world_from_camera)[:3, 3] - true_camera[:3, 3])
    assert 0.03 < off_m < 0.3, off_m  # 5 % of 2 m
    np.testing.assert_allclose(np.asarray(pose.world_from_base)[:3, 3], np.asarray(frame.world_from_camera)[:3, 3],
                               atol=0.3)  # fmt: skip
    error = robot.drifting.error
    back = error[:3, :3] @ start + error[:3, 3]  # where it believes its start is
    robot.on_trajectory("", _line(error[:3, :3] @ robot.body.position_m + error[:3, 3], back))
    _fly(robot, 6.0, true_poses)
    assert np.linalg.norm(robot.body.position_m - start) < 0.1  # flown in its frame: back where it started
    assert robot.closures == []  # facing the other way
    robot.body.look_around(1.0, rise_m=0.0)  # turning, it faces the way it set out
    _fly(robot, 10.0, true_poses)
    assert len(robot.closures) == 1, "back at its start, facing as it did, it closes the loop"
    closure = robot.closures[0]
    assert closure.drift_m > 0.03 and closure.with_frame_id < 5
    for correction in closure.corrections:
        np.testing.assert_allclose(np.asarray(correction.world_from_camera), true_poses[correction.frame_id],
                                   atol=1e-9)  # fmt: skip
