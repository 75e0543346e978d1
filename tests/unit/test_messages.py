import zlib

import numpy as np
import pytest

from liftnav import wire
from liftnav.goal_record import GoalCancelRequest, GoalRecord, GoalRecords, GoalReply, GoalState, NavigateRequest
from liftnav.messages import (
    ArrayBlob,
    CameraIntrinsics,
    Detection,
    Detections,
    FusedDepth,
    MapSlices,
    MessageError,
    ObjectList,
    PlanReply,
    PlanRequest,
    PoseCorrection,
    PoseCorrections,
    RGBDFrame,
    RobotPose,
    Trajectory,
    TrajectoryCheck,
    TrajectoryCheckReply,
)
from tests.conftest import object_instance

INTRINSICS = CameraIntrinsics(width_px=4, height_px=3, fx_px=2.0, fy_px=2.0, cx_px=1.5, cy_px=1.0)
POSE = np.eye(4).tolist()
BLOB = ArrayBlob.from_array(np.arange(12, dtype=np.float32).reshape(3, 4), compress=True)
OBJECT = object_instance()

EXAMPLES = [
    RGBDFrame(
        robot_id="robot1",
        frame_id=7,
        stamp_ns=123,
        world_from_camera=POSE,
        intrinsics=INTRINSICS,
        color_encoding="jpeg",
        color=b"\xff\xd8jpeg",
        depth_png=b"\x89PNG",
        depth_scale_per_m=1000.0,
        instance_png=b"\x89PNG-ids",
        instance_labels={5: "tv", 6: "couch"},
    ),
    RobotPose(robot_id="robot1", stamp_ns=1, world_from_base=POSE),
    MapSlices(
        robot_id="robot1",
        map_version=2,
        stamp_ns=3,
        origin_world_m=(0, 0, 0),
        cell_size_m=0.05,
        shape_xyz=(4, 3, 2),
        full=False,
        z_indices=[1],
        slices=ArrayBlob.from_array(np.ones((1, 4, 3), np.uint8), compress=True),
        distance_mm=ArrayBlob.from_array(np.full((1, 4, 3), 250, np.uint16), compress=True),
        max_distance_m=2.0,
        unknown_is_occupied=True,
    ),
    FusedDepth(
        robot_id="robot1", frame_id=7, stamp_ns=123, world_from_camera=POSE, intrinsics=INTRINSICS, depth_m=BLOB
    ),
    Detections(
        robot_id="robot1",
        frame_id=7,
        stamp_ns=123,
        width_px=4,
        height_px=3,
        backend="sim",
        detections=[
            Detection(
                label="tv", score=0.8, box_xyxy_px=(0, 0, 2, 2), mask=ArrayBlob.from_array(np.ones((2, 2), np.uint8))
            ),
            Detection(label="chair", score=0.5, box_xyxy_px=(1, 1, 3, 3)),
        ],
    ),
    ObjectList(robot_id="robot1", version=4, objects=[OBJECT]),
    PlanRequest(
        robot_id="robot1", request_id="abc", start_world_m=(0, 0, 1), goal_world_m=(1, 2, 3), goal_object=OBJECT
    ),
    PlanReply(
        request_id="abc",
        ok=True,
        planner="astar-seed",
        map_version=3,
        planning_time_ms=12.5,
        goal_world_m=(1, 2, 3),
        points_world_m=ArrayBlob.from_array(np.zeros((5, 3))),
        times_s=ArrayBlob.from_array(np.arange(5.0)),
        min_clearance_m=0.2,
        verified=True,
        robot_radius_m=0.1,
    ),
    PlanReply(request_id="abc", ok=False, reason="no_map", message="no map yet", planner="astar-seed"),
    TrajectoryCheck(robot_id="robot1", request_id="g1", points_world_m=ArrayBlob.from_array(np.zeros((3, 3)))),
    TrajectoryCheckReply(request_id="g1", map_version=4, min_clearance_m=0.05, closest_world_m=(1, 2, 3),
                         robot_radius_m=0.1, keeps_radius=False),  # fmt: skip
    NavigateRequest(robot_id="robot1", query="go to the tv", goal_object=OBJECT),
    GoalCancelRequest(robot_id="robot1", goal_id="g1"),
    GoalReply(record=GoalRecord(goal_id="g1", robot_id="robot1", status=GoalState.HANDED_OVER, created_ns=5)),
    GoalRecords(robot_id="robot1", goals=[GoalRecord(goal_id="g1", robot_id="robot1", status="failed", created_ns=5)]),
    Trajectory(
        robot_id="robot1",
        goal_id="g1",
        planner="astar-seed",
        points_world_m=ArrayBlob.from_array(np.zeros((2, 3))),
        times_s=ArrayBlob.from_array(np.zeros(2)),
    ),
    PoseCorrections(robot_id="robot1", stamp_ns=9, corrections=[PoseCorrection(frame_id=7, stamp_ns=123,
                    world_from_camera=POSE), PoseCorrection(stamp_ns=456, world_from_camera=POSE)]),  # fmt: skip
]


@pytest.mark.parametrize("message", EXAMPLES, ids=lambda m: m.SCHEMA)
def test_every_message_round_trips(message):
    decoded = type(message).decode(message.encode())
    assert decoded == message


def test_arrays_travel_as_bytes_not_json():
    payload = EXAMPLES[3].encode()
    schema, body = wire.unpack(payload)
    assert schema == "liftnav.FusedDepth/2"
    assert body["depth_m"]["data"] == BLOB.data
    np.testing.assert_array_equal(FusedDepth.decode(payload).depth_m.to_array(), np.arange(12).reshape(3, 4))


def test_wrong_schema_and_wrong_version_are_refused():
    payload = EXAMPLES[1].encode()
    with pytest.raises(MessageError, match="schema"):
        RGBDFrame.decode(payload)
    _, body = wire.unpack(payload)
    with pytest.raises(MessageError, match="version '2'"):
        RobotPose.decode(wire.pack("liftnav.RobotPose/2", body))


@pytest.mark.parametrize("cut", [0, 3, 10, -1])
def test_truncated_payloads_are_refused(cut):
    payload = EXAMPLES[0].encode()
    with pytest.raises(MessageError):
        RGBDFrame.decode(payload[:cut] if cut >= 0 else payload[: len(payload) - 1])


def test_garbage_and_bad_bodies_are_refused():
    with pytest.raises(MessageError, match="magic"):
        RobotPose.decode(b"GARBAGE-GARBAGE")
    _, body = wire.unpack(EXAMPLES[1].encode())
    body["world_from_base"][0][3] = float("inf")
    with pytest.raises(ValueError):  # json refuses non-finite numbers before they reach the bus
        wire.pack("liftnav.RobotPose/1", body)
    body["world_from_base"][0][3] = 1.0
    body["world_from_base"][0][0] = 2.0  # not a rotation
    with pytest.raises(MessageError, match="failed validation"):
        RobotPose.decode(wire.pack("liftnav.RobotPose/1", body))


def test_non_finite_pose_is_rejected_at_construction():
    pose = np.eye(4)
    pose[0, 3] = np.nan
    with pytest.raises(ValueError):
        RobotPose(robot_id="r", stamp_ns=0, world_from_base=pose.tolist())


def test_array_blob_checks_its_size():
    blob = ArrayBlob(dtype="float32", shape=(4,), data=b"\x00" * 8)
    with pytest.raises(MessageError, match="needs 16 bytes"):
        blob.to_array()
    for compression, data in (
        ("zlib", zlib.compress(np.zeros(10**6, np.uint8).tobytes())),
        ("zstd", ArrayBlob.from_array(np.zeros(10**6, np.uint8), compress=True).data),
    ):
        bomb = ArrayBlob(dtype="uint8", shape=(2,), compression=compression, data=data)
        with pytest.raises(MessageError, match="needs 2 bytes"):
            bomb.to_array()
        with pytest.raises(MessageError, match="does not"):
            ArrayBlob(dtype="uint8", shape=(2,), compression=compression, data=b"garbage!").to_array()


def test_compressed_arrays_come_back_whole_from_zstd_and_from_zlib_other_writers_send():
    array = np.arange(5000, dtype=np.uint16).reshape(50, 100)
    blob = ArrayBlob.from_array(array, compress=True)
    assert blob.compression == "zstd" and len(blob.data) < array.nbytes
    np.testing.assert_array_equal(blob.to_array(), array)
    zlib_blob = ArrayBlob(dtype="uint16", shape=(50, 100), compression="zlib", data=zlib.compress(array.tobytes()))
    np.testing.assert_array_equal(zlib_blob.to_array(), array)


def test_decode_or_drop_counts_malformed_and_misaddressed_messages():
    from liftnav.bus import BusCounters, decode_or_drop

    counters = BusCounters()
    pose = EXAMPLES[1]
    assert decode_or_drop(pose.encode(), RobotPose, "liftnav/v1/robot1/pose", counters) == pose
    assert decode_or_drop(pose.encode(), RobotPose, "liftnav/v1/robot2/pose", counters) is None
    assert decode_or_drop(b"junk", RobotPose, "liftnav/v1/robot1/pose", counters) is None
    assert counters.received["liftnav/v1/robot1/pose"] == 1
    assert counters.dropped == {"liftnav/v1/robot2/pose": 1, "liftnav/v1/robot1/pose": 1}
