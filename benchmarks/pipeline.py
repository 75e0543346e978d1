"""The perception pipeline of the services run in one process, for benchmarks: a dataset's frames
fused into the mapper's TSDF and planning grid (free space carved every `carve_every_n` frames,
as the mapper does at MAPPER_CARVE_RATE_HZ; the robot's body volume cleared at every pose, as the
mapper does), and, when asked, a detector backend (the sim detector with its default noise unless
another is given: `auto` picks per frame as the service does) and the lifter on the mapper's fused
depth (cast as the mapper serves it), with the evidence rules the detector's model asks for.

With drift (liftnav_tools/sim/pose_drift.py) every frame is fused and lifted at the pose a
drifting odometry reports; following the loop closures' corrections, the mapper's keyframes move
and the map is fused again from them (services/mapper/keyframes.py, refusion.py), and the
lifter's observations move with their frames (ObjectRegistry.follow_corrections), as the
services do; ignoring them, the drifted map and registry stay."""

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from liftnav.images import decode_uint16_png
from liftnav.masks import full_mask
from liftnav_tools.datasets import open_dataset
from liftnav_tools.play import frame_message
from liftnav_tools.sim.pose_drift import DriftingPoses, DriftParams
from services.detector.sim_backend import COCO_NAVIGATION_LABELS, SimBackend, SimDetectorParams
from services.lifter.evidence import registry_params_for
from services.lifter.lifting import CameraView, Observation, lift_detections
from services.lifter.pose_track import PoseTrack
from services.lifter.registry import ObjectRegistry, RegistryParams
from services.mapper.keyframes import KeyframeStore
from services.mapper.mapping import Mapper
from services.mapper.refusion import refuse
from services.mapper.settings import MapperSettings
from services.mapper.tsdf import TsdfParams

FUSED_DEPTH_STRIDE_PX = MapperSettings.model_fields["fused_depth_stride_px"].default
PLANNING_CELL_M = MapperSettings.model_fields["planning_cell_m"].default


@dataclass
class Perception:
    mapper: Mapper
    registry: ObjectRegistry | None
    truth: list[dict]  # objects.json beside the dataset, when there is one
    detections: int = 0
    detections_by_backend: dict[str, int] = field(default_factory=dict)
    last_world_from_camera: np.ndarray | None = None  # where the robot stands after the run (4x4)
    lifted_frames: list[tuple[list[Observation], CameraView]] = field(default_factory=list)  # what the lifter got
    lift_ms: list[float] = field(default_factory=list)  # per lifted frame, wall clock
    lift_cpu_ms: list[float] = field(default_factory=list)  # per lifted frame, this thread's CPU time
    corrections_s: list[float] = field(default_factory=list)  # each correction followed: map and registry
    closures: int = 0  # loop closures the drift made (followed or not)
    keyframe_bytes: int = 0  # the keyframe store at the end (drift only)
    keyframes: int = 0


def perceive(
    dataset_dir: Path,
    *,
    bounds_m: tuple[np.ndarray, np.ndarray],
    lift: bool,
    carve_every_n: int = 3,
    on_frame: Callable[[Perception], None] | None = None,
    label: str = "",
    detector=None,
    dataset=None,
    drift: DriftParams | None = None,
    follow_corrections: bool = True,
) -> Perception:
    """Runs every frame through the pipeline; on_frame(perception) after each one. Lifting is
    timed by the wall clock and by this thread's CPU time (they part when something else takes
    the lifting thread's core). detector: a DetectorBackend (services/detector/backends.py),
    default the sim backend; dataset: dataset_dir opened already (its reader's levelling kept)."""
    dataset = dataset if dataset is not None else open_dataset(dataset_dir)
    detector = detector if detector is not None else SimBackend(SimDetectorParams())

    def new_mapper() -> Mapper:
        return Mapper(
            TsdfParams(block_count=100_000, integrate_color=False),
            planning_cell_m=PLANNING_CELL_M,
            bounds_min_m=np.asarray(bounds_m[0], float) - 0.4,
            bounds_max_m=np.asarray(bounds_m[1], float) + 0.4,
        )

    mapper = new_mapper()
    drifting = None if drift is None else DriftingPoses(drift)
    keyframes, poses = KeyframeStore(), PoseTrack()
    beside = Path(dataset_dir) if Path(dataset_dir).is_dir() else Path(dataset_dir).parent  # a bag file's folder
    truth = []
    if (beside / "objects.json").is_file():
        truth = [o for o in json.loads((beside / "objects.json").read_text()) if o["label"] in COCO_NAVIGATION_LABELS]
    perception = Perception(mapper, ObjectRegistry(RegistryParams()) if lift else None, truth)
    evidence = None
    for i, frame in enumerate(tqdm(dataset, desc=label or f"perceiving {dataset_dir.name}", unit="frame")):
        depth = decode_uint16_png(frame.depth_png)
        camera_matrix = frame.intrinsics.matrix()
        pose, closure = np.asarray(frame.world_from_camera, float), None
        if drifting is not None:
            pose, closure = drifting.step(frame.frame_id, frame.frame_id, pose)
        mapper.integrate_frame(depth, frame.depth_scale_per_m, camera_matrix, pose)
        mapper.clear_body(pose)
        perception.last_world_from_camera = pose
        if i % carve_every_n == 0:
            mapper.carve(depth, frame.depth_scale_per_m, camera_matrix, pose)
        if drifting is not None:
            keyframes.add(frame.frame_id, frame.frame_id, pose, camera_matrix, depth, frame.depth_scale_per_m, None)
            poses.add(frame.frame_id, frame.frame_id, pose)
        if lift:
            fused = mapper.tsdf.raycast_depth(
                mapper.last_block_keys,
                camera_matrix,
                pose,
                depth.shape[1],
                depth.shape[0],
                stride_px=FUSED_DEPTH_STRIDE_PX,
            )
            message = frame_message(frame, "bench", frame.frame_id)
            backend = detector.for_frame(message)
            (height, width), detections = backend.detect(message)
            if backend.evidence != evidence:  # as the lifter follows Detections.evidence
                evidence = backend.evidence
                perception.registry.params = registry_params_for(RegistryParams(), evidence, set())
            perception.detections += len(detections)
            perception.detections_by_backend[backend.name] = (
                perception.detections_by_backend.get(backend.name, 0) + len(detections)
            )
            frame_depth_m = depth.astype(np.float32) / np.float32(frame.depth_scale_per_m)  # as the mapper sends it
            started, started_cpu = time.perf_counter(), time.thread_time()
            view = CameraView(frame.frame_id, fused, camera_matrix, pose, frame_depth_m=frame_depth_m)
            observations = lift_detections(
                ((d.label, d.score, _full_mask(d, height, width), d.mask is None) for d in detections), view
            )
            perception.registry.add(observations, view)
            perception.lifted_frames.append((observations, view))
            perception.lift_ms.append((time.perf_counter() - started) * 1000)
            perception.lift_cpu_ms.append((time.thread_time() - started_cpu) * 1000)
        if closure is not None:
            perception.closures += 1
            if follow_corrections:
                started = time.perf_counter()
                keyframes.correct(closure.corrections)
                mapper = perception.mapper = refuse(new_mapper, keyframes.keyframes).mapper
                if lift:
                    perception.registry.flush()
                    perception.registry.follow_corrections(poses.deltas(closure.corrections))
                perception.corrections_s.append(time.perf_counter() - started)
        if on_frame is not None:
            on_frame(perception)
    mapper.update_grid()
    if lift:
        perception.registry.flush()
    perception.keyframes, perception.keyframe_bytes = len(keyframes), keyframes.nbytes
    return perception


def _full_mask(detection, height_px: int, width_px: int) -> np.ndarray:
    """(H, W) bool: the detection's mask, or its box when it has none (as the lifter gets it)."""
    return detection.mask if detection.mask is not None else full_mask(None, detection.box_xyxy_px, width_px, height_px)
