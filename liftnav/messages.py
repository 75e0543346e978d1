"""Every message on the LiftNav bus: frozen, versioned pydantic models (docs/architecture.md, "The bus").

Each class names its schema (`SCHEMA = "liftnav.PlanRequest/2"`); `encode()` gives the wire
payload (liftnav.wire), `decode()` validates one and raises MessageError for anything malformed,
of another schema, or of another version. Images travel as their JPEG/PNG bytes, arrays as
ArrayBlob (raw or zlib bytes plus dtype and shape), never as JSON lists.
"""

import io
import zlib
from typing import Annotated, ClassVar, Literal, Self

import numpy as np
import zstandard
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, model_validator

from liftnav import wire

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = tuple[FiniteFloat, FiniteFloat, FiniteFloat]
Row4 = tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat]


def _check_rigid(matrix: tuple) -> tuple:
    m = np.asarray(matrix, dtype=np.float64)
    if not np.allclose(m[3], [0.0, 0.0, 0.0, 1.0], atol=1e-6):
        raise ValueError("the last row of a 4x4 transform must be [0, 0, 0, 1]")
    if not np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-3):
        raise ValueError("the rotation part of a 4x4 transform must be orthonormal")
    return matrix


Matrix4 = Annotated[tuple[Row4, Row4, Row4, Row4], AfterValidator(_check_rigid)]
ID_PATTERN = r"^[A-Za-z0-9_\-]{1,64}$"  # what a robot or goal id can be
Id = Annotated[str, Field(min_length=1, max_length=64, pattern=ID_PATTERN)]


class MessageError(ValueError):
    """A bus payload that cannot be used: malformed, truncated, wrong schema or version."""


class Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Message(Model):
    SCHEMA: ClassVar[str]

    def encode(self) -> bytes:
        return wire.pack(self.SCHEMA, self.model_dump(mode="python"))

    @classmethod
    def decode(cls, payload: bytes) -> Self:
        try:
            schema, body = wire.unpack(payload)
        except wire.WireError as exc:
            raise MessageError(str(exc)) from None
        if schema != cls.SCHEMA:
            name, _, version = schema.partition("/")
            expected_name = cls.SCHEMA.partition("/")[0]
            what = f"version {version!r}" if name == expected_name else f"schema {schema!r}"
            raise MessageError(f"expected {cls.SCHEMA}, got {what}")
        try:
            return cls.model_validate(body)
        except ValidationError as exc:
            raise MessageError(
                f"{cls.SCHEMA} failed validation: {exc.error_count()} errors, "
                f"first: {exc.errors()[0]['loc']} {exc.errors()[0]['msg']}"
            ) from None


_DTYPES = Literal["bool", "uint8", "uint16", "int32", "int64", "float32", "float64"]


class ArrayBlob(Model):
    """An n-d array as bytes (C order), optionally compressed: zstd (level 1) when we compress,
    zlib read as well (what earlier versions and other writers send). zstd level 1 took 43 ms
    where zlib level 1 took 106 ms on a floor map's 10.8 MB of distances, for a smaller result,
    and 37 against 415 ms on data that hardly compresses."""

    dtype: _DTYPES
    shape: tuple[Annotated[int, Field(ge=0)], ...]
    compression: Literal["none", "zlib", "zstd"] = "none"
    data: bytes

    @classmethod
    def from_array(cls, array: np.ndarray, *, compress: bool = False) -> "ArrayBlob":
        array = np.ascontiguousarray(array)
        return cls(
            dtype=str(array.dtype),
            shape=array.shape,
            compression="zstd" if compress else "none",  # compressed from the array's own buffer: no copy
            data=zstandard.ZstdCompressor(level=1).compress(array.reshape(-1).view(np.uint8))
            if compress
            else array.tobytes(),
        )

    def to_array(self) -> np.ndarray:
        dtype = np.dtype(self.dtype)
        expected = int(np.prod(self.shape, dtype=np.int64)) * dtype.itemsize
        raw = self.data
        if self.compression == "zlib":
            inflater = zlib.decompressobj()
            try:
                raw = inflater.decompress(raw, expected + 1)
            except zlib.error as exc:
                raise MessageError(f"array data does not inflate: {exc}") from None
        elif self.compression == "zstd":
            try:  # at most the bytes the shape needs, plus one to tell a longer stream
                with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(raw)) as reader:
                    raw = reader.read(expected + 1)
            except zstandard.ZstdError as exc:
                raise MessageError(f"array data does not decompress: {exc}") from None
        if len(raw) != expected:
            raise MessageError(f"array of shape {self.shape} {self.dtype} needs {expected} bytes, got {len(raw)}")
        return np.frombuffer(raw, dtype=dtype).reshape(self.shape)


class CameraIntrinsics(Model):
    width_px: Annotated[int, Field(gt=0, le=8192)]
    height_px: Annotated[int, Field(gt=0, le=8192)]
    fx_px: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    fy_px: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    cx_px: FiniteFloat
    cy_px: FiniteFloat

    def matrix(self) -> np.ndarray:
        """K, 3x3 float64."""
        return np.array([[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]])

    @classmethod
    def pinhole(cls, width_px: int, height_px: int, hfov_rad: float) -> "CameraIntrinsics":
        """A centred pinhole of square pixels with this horizontal field of view."""
        f = 0.5 * width_px / np.tan(hfov_rad / 2)
        return cls(width_px=width_px, height_px=height_px, fx_px=f, fy_px=f, cx_px=width_px / 2 - 0.5,
                   cy_px=height_px / 2 - 0.5)  # fmt: skip

    def scaled(self, factor: float) -> "CameraIntrinsics":
        """The same camera's image `factor` times as large (OpenCV pixel centres: x -> (x + 0.5) f - 0.5)."""
        return CameraIntrinsics(
            width_px=round(self.width_px * factor),
            height_px=round(self.height_px * factor),
            fx_px=self.fx_px * factor,
            fy_px=self.fy_px * factor,
            cx_px=(self.cx_px + 0.5) * factor - 0.5,
            cy_px=(self.cy_px + 0.5) * factor - 0.5,
        )


class RGBDFrame(Message):
    """One RGB-D frame. The camera uses the OpenCV convention (x right, y down, z forward)."""

    SCHEMA: ClassVar[str] = "liftnav.RGBDFrame/1"
    robot_id: Id
    frame_id: Annotated[int, Field(ge=0)]
    stamp_ns: Annotated[int, Field(ge=0)]
    world_from_camera: Matrix4
    intrinsics: CameraIntrinsics
    color_encoding: Literal["jpeg", "png"]
    color: bytes
    depth_png: bytes = Field(description="uint16 PNG; metres = value / depth_scale_per_m")
    depth_scale_per_m: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    # A simulator's semantic camera: uint16 PNG of instance ids, and the label of each id.
    instance_png: bytes | None = None
    instance_labels: dict[int, str] = {}


class RobotPose(Message):
    SCHEMA: ClassVar[str] = "liftnav.RobotPose/1"
    robot_id: Id
    stamp_ns: Annotated[int, Field(ge=0)]
    world_from_base: Matrix4
    velocity_world_mps: Vec3 | None = Field(None, description="the base's velocity, when the robot knows it")


class PoseCorrection(Model):
    """A past frame's (or keyframe's) revised camera pose: by frame_id where the sender numbers
    frames as the rgbd stream does, else by its stamp."""

    frame_id: Annotated[int, Field(ge=0)] | None = None
    stamp_ns: Annotated[int, Field(ge=0)]
    world_from_camera: Matrix4


class PoseCorrections(Message):
    """Revised poses of past frames, as a SLAM system gives them when it closes a loop or
    optimises its pose graph (ORB-SLAM3's and RTAB-Map's corrected keyframes); the frames
    between two corrected ones move with the one before them."""

    SCHEMA: ClassVar[str] = "liftnav.PoseCorrections/1"
    robot_id: Id
    stamp_ns: Annotated[int, Field(ge=0)] = Field(description="when the correction was made")
    reason: Annotated[str, Field(max_length=200)] = "loop_closure"
    corrections: Annotated[list[PoseCorrection], Field(min_length=1, max_length=100_000)]


class MapMoving(Message):
    """The mapper is fusing its map again at corrected poses: the map served now (from_version)
    is about to move, and a plan made on it would be in the frame the correction leaves; the next
    version is the moved map (services/mapper/service.py)."""

    SCHEMA: ClassVar[str] = "liftnav.MapMoving/1"
    robot_id: Id
    stamp_ns: Annotated[int, Field(ge=0)]
    from_version: Annotated[int, Field(ge=0)]
    reason: Annotated[str, Field(max_length=200)] = ""


class PersonSeen(Model):
    """A person as the upright cylinder they fill, world frame: centre, radius, bottom and top."""

    centre_world_m: tuple[FiniteFloat, FiniteFloat]
    radius_m: Annotated[float, Field(gt=0, le=5)]
    z_range_m: tuple[FiniteFloat, FiniteFloat]
    stamp_ns: Annotated[int, Field(ge=0)]  # the frame they were seen in


class PeopleSeen(Message):
    """The people the robot's mapper kept out of its map in its newest frames (services/mapper/
    people.py): obstacles while seen; an empty list when none is seen any more."""

    SCHEMA: ClassVar[str] = "liftnav.PeopleSeen/1"
    robot_id: Id
    stamp_ns: Annotated[int, Field(ge=0)]  # of the frame this list holds for
    people: list[PersonSeen]


class MapSlices(Message):
    """z-slices of the planning grid, or of a patch of it: cell states UNKNOWN / FREE / OCCUPIED
    and the Euclidean distance from each cell centre to the nearest obstacle cell centre.

    The grid is shape_xyz cells; cell (i, j, k) covers origin + [i, j, k] * cell_size_m ...
    + cell_size_m (world frame): the planning cell (5 cm by default), not the mapper's TSDF voxel.
    `slices` is (len(z_indices), px, py) uint8, indexed [z, x, y]: the cells x from
    patch_xy_lo_cells[0] to + px, y from patch_xy_lo_cells[1] to + py, of each listed z;
    `distance_mm` the same shape, uint16 millimetres, clamped at max_distance_m. Obstacles are the
    occupied cells, and the unknown ones when `unknown_is_occupied`. `full` means the message
    holds every cell of the grid (the patch is all of it); otherwise it updates the cells it
    holds, and a grid that grew keeps the cells it had, its new ones UNKNOWN
    (liftnav/map_grid.py says when a follower can apply that).
    """

    SCHEMA: ClassVar[str] = "liftnav.MapSlices/5"
    UNKNOWN: ClassVar[int] = 0
    FREE: ClassVar[int] = 1
    OCCUPIED: ClassVar[int] = 2

    robot_id: Id
    map_version: Annotated[int, Field(ge=0)]
    stamp_ns: Annotated[int, Field(ge=0)] = Field(description="when the message was made (the mapper's clock)")
    frames_through_stamp_ns: Annotated[int, Field(ge=0)] = Field(
        0, description="the stamp of the newest frame this map holds, fused and its body volume cleared (0: none)"
    )
    origin_world_m: Vec3
    cell_size_m: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    shape_xyz: tuple[Annotated[int, Field(ge=1)], Annotated[int, Field(ge=1)], Annotated[int, Field(ge=1)]]
    full: bool
    z_indices: list[Annotated[int, Field(ge=0)]]
    patch_xy_lo_cells: tuple[Annotated[int, Field(ge=0)], Annotated[int, Field(ge=0)]] = (0, 0)
    slices: ArrayBlob
    distance_mm: ArrayBlob
    max_distance_m: Annotated[float, Field(gt=0, le=65.0)]
    unknown_is_occupied: bool


class FusedDepth(Message):
    """Depth raycast from the TSDF at a frame's pose (the paper's fused depth map); 0 = no surface.
    Published as a frame is fused, it carries that frame's own depth too: what the camera sees now,
    before the map has caught up with it (a thing taken off a wall)."""

    SCHEMA: ClassVar[str] = "liftnav.FusedDepth/2"
    robot_id: Id
    frame_id: Annotated[int, Field(ge=0)]
    stamp_ns: Annotated[int, Field(ge=0)]
    world_from_camera: Matrix4
    intrinsics: CameraIntrinsics
    depth_m: ArrayBlob = Field(description="(H, W) float32 metres")
    frame_depth_mm: ArrayBlob | None = Field(
        None,
        description="(H, W) uint16 millimetres (half float32's bytes): the frame's own depth as fused, people's "
        "pixels 0; none when asked for later",
    )


class Detection(Model):
    label: Annotated[str, Field(min_length=1, max_length=64)]
    score: Annotated[float, Field(ge=0, le=1)]
    box_xyxy_px: tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat]
    mask: ArrayBlob | None = Field(None, description="uint8 0/1 of the box crop, (y1-y0, x1-x0) of the integer box")


class EvidenceRules(Model):
    """What a detector's model asks of the registry before an object counts (its metadata): the
    share of the frames that should show an object that must detect it, how many such frames
    are weighed first, and from how many camera places it must have been seen."""

    min_support: Annotated[float, Field(ge=0, le=1)]
    min_looks: Annotated[int, Field(ge=0)]
    min_views: Annotated[int, Field(ge=1)]

    def describe(self) -> str:
        return f"support >= {self.min_support:.2f} over >= {self.min_looks} looks, >= {self.min_views} views"


class Detections(Message):
    SCHEMA: ClassVar[str] = "liftnav.Detections/2"
    robot_id: Id
    frame_id: Annotated[int, Field(ge=0)]
    stamp_ns: Annotated[int, Field(ge=0)]
    width_px: Annotated[int, Field(gt=0)]
    height_px: Annotated[int, Field(gt=0)]
    backend: str
    detections: list[Detection]
    evidence: EvidenceRules | None = Field(None, description="the model's evidence rules; none: the lifter's own")


class ObjectInstance(Model):
    id: Annotated[int, Field(ge=0)]
    label: str
    centroid_world_m: Vec3
    aabb_min_world_m: Vec3
    aabb_max_world_m: Vec3
    score: Annotated[float, Field(ge=0, le=1)]
    observations: Annotated[int, Field(ge=0)]
    first_seen_ns: Annotated[int, Field(ge=0)]
    last_seen_ns: Annotated[int, Field(ge=0)]
    state: Literal["present", "missing"] = "present"  # missing: its place was seen empty (ObjectChange)
    missing_since_ns: Annotated[int, Field(ge=0)] | None = None  # the frame that showed it missing


class ObjectList(Message):
    """The lifter's registry for one robot."""

    SCHEMA: ClassVar[str] = "liftnav.ObjectList/2"
    robot_id: Id
    version: Annotated[int, Field(ge=0)]
    objects: list[ObjectInstance]


ObjectChangeKind = Literal["appeared", "moved", "missing", "found", "removed"]


class ObjectChange(Message):
    """A change of a robot's registry (services/lifter/changes.py): an object `appeared` (it earned
    its place), `moved` (seen elsewhere once its old place was seen empty: its id kept), went
    `missing` (its place seen empty), was `found` at its place again, or was `removed`. `stamp_ns`
    is the frame that decided it; `evidence` says what was seen, in a sentence."""

    SCHEMA: ClassVar[str] = "liftnav.ObjectChange/1"
    robot_id: Id
    object_id: Annotated[int, Field(ge=0)]
    label: str
    kind: ObjectChangeKind
    stamp_ns: Annotated[int, Field(ge=0)]
    position_world_m: Vec3  # where it is now (missing, removed: where it was)
    from_world_m: Vec3 | None = None  # moved: where it was
    evidence: str


class ObjectHistory(Message):
    """One object's changes, oldest first (the lifter's `objects/history?id=N`)."""

    SCHEMA: ClassVar[str] = "liftnav.ObjectHistory/1"
    robot_id: Id
    object_id: Annotated[int, Field(ge=0)]
    changes: list[ObjectChange]


class PlanRequest(Message):
    """Plan from start to a goal given as a position (`goal_world_m`), as an object the caller
    resolved (`goal_object`; `goal_world_m` is then its centroid unless given), or as the id of an
    object in the robot's registry (`goal_object_id`, resolved by the planner). An object goal is
    planned to its approach point, or to its centroid with `goal_mode="centroid"` (the paper's).
    `goal_mode="explore"` needs no goal: the planner picks the next frontier to look around at
    (services/planner/frontiers.py): one within `explore_band_world_m` (z from, to; the navigator's
    choice, around the robot's mean height), its viewpoint
    not near one already `visited_world_m`. A robot in motion is planned for from its
    velocity `start_velocity_world_mps`: the trajectory starts at that speed. `start_stamp_ns`,
    the stamp of the pose the start is from: a start the map blocks because it has not yet
    fused that pose (and cleared the body there) is planned again once it has."""

    SCHEMA: ClassVar[str] = "liftnav.PlanRequest/3"
    robot_id: Id
    request_id: Annotated[str, Field(min_length=1, max_length=64)]
    start_world_m: Vec3
    goal_world_m: Vec3 | None = None
    goal_object: ObjectInstance | None = None
    goal_object_id: Annotated[int, Field(ge=0)] | None = None
    goal_mode: Literal["approach", "centroid", "explore"] = "approach"
    timeout_s: Annotated[float, Field(gt=0, le=60)] = 5.0
    start_velocity_world_mps: Vec3 | None = None
    explore_band_world_m: tuple[FiniteFloat, FiniteFloat] | None = None
    visited_world_m: Annotated[list[Vec3], Field(max_length=1000)] = []
    start_stamp_ns: Annotated[int, Field(ge=0)] | None = None

    @model_validator(mode="after")
    def _one_goal(self) -> Self:
        if self.goal_object is not None and self.goal_object_id is not None:
            raise ValueError("give goal_object or goal_object_id, not both")
        has_goal = not (self.goal_world_m is None and self.goal_object is None and self.goal_object_id is None)
        if self.goal_mode == "explore" and has_goal:
            raise ValueError("an explore request picks its own goal: give no goal_world_m, goal_object, goal_object_id")
        if self.goal_mode != "explore" and not has_goal:
            raise ValueError("a plan request needs a goal: goal_world_m, goal_object or goal_object_id")
        if self.goal_mode == "explore" and self.explore_band_world_m is None:
            raise ValueError("an explore request gives the heights to look in: explore_band_world_m (z from, to)")
        return self


# A query refused because the service cannot write its state (disk full, read-only) starts with
# this; the gateway answers 507 Insufficient Storage for it.
STORAGE_ERROR = "storage error: "

REASON_CODES = (
    "no_map",
    "start_outside_map",
    "goal_outside_map",
    "start_blocked",
    "goal_blocked",
    "goal_unreachable",
    "timeout",
    "invalid_request",
    "unknown_object",
    "busy",
    "internal_error",
    "no_frontier",  # an explore request: no frontier is left that the robot can reach
    "unsafe_trajectory",  # the only path found does not keep the robot radius: never handed over
)
# Nav2's nav2_msgs/action/ComputePathToPose error codes for our reasons (0: none), so that a ROS 2
# client can branch as it does on Nav2's planner server; a reason without a counterpart is UNKNOWN.
NAV2_UNKNOWN = 200
NAV2_ERROR_CODES = {
    "start_outside_map": 203,  # START_OUTSIDE_MAP
    "goal_outside_map": 204,  # GOAL_OUTSIDE_MAP
    "start_blocked": 205,  # START_OCCUPIED
    "goal_blocked": 206,  # GOAL_OCCUPIED
    "timeout": 207,  # TIMEOUT
    "goal_unreachable": 208,  # NO_VALID_PATH
    "unsafe_trajectory": 208,  # NO_VALID_PATH: the only path found does not keep the robot radius
}


def nav2_error_code(reason: str | None) -> int:
    """Nav2's ComputePathToPose code for a reason code (None: success, 0)."""
    return 0 if reason is None else NAV2_ERROR_CODES.get(reason, NAV2_UNKNOWN)


class PlanReply(Message):
    """A trajectory, or a reason code with a sentence (failures travel as data). `ok` holds only
    for a trajectory that keeps the robot radius from the map all along (`verified`): what the
    planner hands over never needs refusing; a path that does not is `unsafe_trajectory`."""

    SCHEMA: ClassVar[str] = "liftnav.PlanReply/3"
    request_id: str
    ok: bool
    reason: Literal[REASON_CODES] | None = None
    message: str = ""
    planner: str = Field(description="the profile whose path this is: the configured one, or astar-seed on a fallback")
    fallback_reason: str | None = Field(
        None, description="why the configured profile's path was not used (None: it was)"
    )
    map_version: int = -1
    planning_time_ms: FiniteFloat = 0.0
    goal_world_m: Vec3 | None = None
    points_world_m: ArrayBlob | None = Field(None, description="(N, 3) float64, world frame, metres")
    times_s: ArrayBlob | None = Field(None, description="(N,) float64 seconds from the start")
    min_clearance_m: FiniteFloat | None = Field(
        None, description="least distance from the map's surfaces along the whole trajectory, sampled every <= 2 cm"
    )
    verified: bool = Field(False, description="min_clearance_m keeps the robot radius: safe to fly in this map")
    robot_radius_m: FiniteFloat | None = Field(None, description="the radius `verified` was checked against")
    frontiers_world_m: ArrayBlob | None = Field(
        None, description="explore: (F, 3) float64 centroids of the frontiers left, the one planned to first"
    )
    explored_m3: FiniteFloat | None = Field(None, description="explore: the volume the map knows (free or occupied)")
    nav2_error_code: int = Field(0, description="Nav2 ComputePathToPose error code of `reason` (0: none)")

    @model_validator(mode="before")
    @classmethod
    def _nav2_code_from_reason(cls, data):
        if isinstance(data, dict) and "nav2_error_code" not in data:
            data = data | {"nav2_error_code": nav2_error_code(data.get("reason"))}
        return data

    @model_validator(mode="after")
    def _nav2_code_follows_reason(self) -> Self:
        if self.nav2_error_code != nav2_error_code(self.reason):
            raise ValueError(f"nav2_error_code {self.nav2_error_code} does not match reason {self.reason!r}")
        if self.ok and not self.verified:
            raise ValueError("an ok plan is a verified one: it keeps the robot radius from the map")
        return self


class TrajectoryCheck(Message):
    """Does the rest of a trajectory (from where the robot is) still keep the robot radius from the
    robot's map as it is now? The planner answers with a TrajectoryCheckReply."""

    SCHEMA: ClassVar[str] = "liftnav.TrajectoryCheck/1"
    robot_id: Id
    request_id: Annotated[str, Field(min_length=1, max_length=64)]
    points_world_m: ArrayBlob = Field(description="(N, 3) float64, world frame, metres: the robot's position first")


class TrajectoryCheckReply(Message):
    SCHEMA: ClassVar[str] = "liftnav.TrajectoryCheckReply/1"
    request_id: str
    map_version: int = Field(description="the map checked against; -1: none yet (nothing checked)")
    min_clearance_m: FiniteFloat | None = Field(None, description="least distance from the map's surfaces (<= 2 cm)")
    closest_world_m: Vec3 | None = Field(None, description="where the trajectory comes closest")
    robot_radius_m: FiniteFloat
    keeps_radius: bool | None = Field(description="min_clearance_m keeps robot_radius_m; None: no map yet")


class Trajectory(Message):
    """The trajectory a robot should follow now. Its time 0 is the robot's state at
    `start_stamp_ns` (the pose it was planned from): a robot in motion joins it at its time now.
    With `look_around_at_end` (an exploration's frontier) the robot looks around on arrival and
    reports `arrived` once it has."""

    SCHEMA: ClassVar[str] = "liftnav.Trajectory/1"
    robot_id: Id
    goal_id: str
    planner: str
    points_world_m: ArrayBlob
    times_s: ArrayBlob
    start_stamp_ns: Annotated[int, Field(ge=0)] | None = None
    look_around_at_end: bool = False


class GoalProgress(Message):
    """A robot's progress on a goal's trajectory, from whatever flies it (the simulator): executing
    (with the distance and time left), arrived (at rest within the tolerance of its end) or
    stopped (canceled: braked to rest where it was)."""

    SCHEMA: ClassVar[str] = "liftnav.GoalProgress/1"
    robot_id: Id
    goal_id: str
    stamp_ns: Annotated[int, Field(ge=0)]
    state: Literal["executing", "arrived", "stopped"]
    distance_remaining_m: Annotated[float, Field(ge=0, allow_inf_nan=False)]
    eta_s: Annotated[float, Field(ge=0, allow_inf_nan=False)]
    position_world_m: Vec3


class GoalCancel(Message):
    """Stop the goal's trajectory: brake to rest where the robot is."""

    SCHEMA: ClassVar[str] = "liftnav.GoalCancel/1"
    robot_id: Id
    goal_id: str


class SplatRenderRequest(Message):
    """A view of the robot's map from this camera pose, with these intrinsics: its Gaussian splat's
    (gs/render) or its TSDF's (map/view)."""

    SCHEMA: ClassVar[str] = "liftnav.SplatRenderRequest/1"
    robot_id: Id
    world_from_camera: Matrix4
    intrinsics: CameraIntrinsics


class MapView(Message):
    """The mapper's answer to a view request: the TSDF's fused colour (PNG; black where no surface)."""

    SCHEMA: ClassVar[str] = "liftnav.MapView/1"
    robot_id: Id
    render_ms: FiniteFloat
    color_png: bytes


class SplatView(Message):
    """The splatter's answer: colour (PNG) and depth (uint16 PNG, millimetres) from the pose asked."""

    SCHEMA: ClassVar[str] = "liftnav.SplatView/1"
    robot_id: Id
    gaussians: Annotated[int, Field(ge=0)]
    render_ms: FiniteFloat
    color_png: bytes
    depth_png: bytes
