"""Mapper bus wiring: rgbd frames in; fused depth, map slices (and a full-map queryable) out."""

import logging
import time

import numpy as np
import zenoh

from liftnav import keys
from liftnav.bus import BusCounters, Inbox, declare_presence, subscribe
from liftnav.images import decode_uint16_png
from liftnav.messages import ArrayBlob, FusedDepth, MapSlices, RGBDFrame
from services.mapper.mapping import Mapper
from services.mapper.settings import MapperSettings
from services.mapper.slices import SliceTracker
from services.mapper.tsdf import TsdfParams

log = logging.getLogger(__name__)


def depth_of(frame: RGBDFrame) -> np.ndarray:
    """The frame's depth in metres, (H, W) float32; ValueError if it does not fit the frame."""
    depth = decode_uint16_png(frame.depth_png)
    expected = (frame.intrinsics.height_px, frame.intrinsics.width_px)
    if depth.shape != expected:
        raise ValueError(
            f"depth image is {depth.shape[1]}x{depth.shape[0]}, intrinsics say {expected[1]}x{expected[0]}"
        )
    return depth.astype(np.float32) / np.float32(frame.depth_scale_per_m)


class MapperService:
    def __init__(self, settings: MapperSettings, session: zenoh.Session) -> None:
        self.settings = settings
        self.session = session
        self.mapper = Mapper(
            TsdfParams(
                voxel_size_m=settings.voxel_size_m,
                block_resolution=settings.block_resolution,
                block_count=settings.block_count,
                trunc_voxel_multiplier=settings.trunc_voxel_multiplier,
                depth_max_m=settings.depth_max_m,
                device=settings.device,
            ),
            planning_cell_m=settings.planning_cell_m,
            bounds_min_m=settings.bounds_min_m,
            bounds_max_m=settings.bounds_max_m,
            carve_stride_px=settings.carve_stride_px,
        )
        self.counters = BusCounters()
        self.inbox = Inbox({"frame": settings.frame_queue, "query": 16})
        self.slices = SliceTracker()
        self.map_version = 0

    def run(self, stop) -> None:
        robot = self.settings.robot_id
        declared = [
            subscribe(
                self.session, keys.rgbd(robot), RGBDFrame, lambda _k, m: self.inbox.put("frame", m), self.counters
            ),
            self.session.declare_queryable(keys.map_slices(robot), lambda q: self.inbox.put("query", q)),
        ]
        self._slices_pub = self.session.declare_publisher(keys.map_slices(robot))
        self._depth_pub = self.session.declare_publisher(keys.fused_depth(robot))
        declared += [self._slices_pub, self._depth_pub, declare_presence(self.session, "mapper")]
        log.info(
            "mapper for %s ready (voxel %.3f m, planning cell %.3f m, device %s)",
            robot,
            self.settings.voxel_size_m,
            self.settings.planning_cell_m,
            self.settings.device,
        )
        next_publish = time.monotonic()
        try:
            while not stop.is_set():
                item = self.inbox.get(timeout_s=0.05)
                if item is not None:
                    kind, payload = item
                    if kind == "frame":
                        self._on_frame(payload)
                    else:
                        self._on_query(payload)
                if time.monotonic() >= next_publish:
                    next_publish = time.monotonic() + 1.0 / self.settings.publish_rate_hz
                    self._publish_changes()
        finally:
            for entity in declared:
                entity.undeclare()

    def _on_frame(self, frame: RGBDFrame) -> None:
        key = keys.rgbd(frame.robot_id)
        try:
            depth_m = depth_of(frame)
        except ValueError as exc:
            self.counters.count("dropped", key)
            log.warning("dropped frame %d on %s: %s", frame.frame_id, key, exc)
            return
        camera_matrix = frame.intrinsics.matrix()
        world_from_camera = np.asarray(frame.world_from_camera)
        self.mapper.integrate_frame(depth_m, camera_matrix, world_from_camera)
        if self.mapper.frames_integrated % self.settings.fused_depth_every_n == 0:
            fused = self.mapper.fused_depth(camera_matrix, world_from_camera, depth_m.shape[1], depth_m.shape[0])
            self._depth_pub.put(
                FusedDepth(
                    robot_id=frame.robot_id,
                    frame_id=frame.frame_id,
                    stamp_ns=frame.stamp_ns,
                    world_from_camera=frame.world_from_camera,
                    intrinsics=frame.intrinsics,
                    depth_m=ArrayBlob.from_array(fused, compress=True),
                ).encode()
            )

    def _refresh_grid(self) -> None:
        """Folds the frames fused since the last call into the planning grid; a new map version."""
        if self.mapper.update_grid():
            self.map_version += 1

    def _map_message(
        self, crop_origin_cells: np.ndarray, crop: np.ndarray, z_indices: list[int], *, full: bool
    ) -> MapSlices:
        origin = self.mapper.grid.origin_m + crop_origin_cells * self.mapper.grid.cell_size_m
        slices = np.ascontiguousarray(np.moveaxis(crop[:, :, z_indices], 2, 0))
        return MapSlices(
            robot_id=self.settings.robot_id,
            map_version=self.map_version,
            stamp_ns=time.time_ns(),
            origin_world_m=tuple(origin),
            voxel_size_m=self.mapper.grid.cell_size_m,
            shape_xyz=crop.shape,
            full=full,
            z_indices=z_indices,
            slices=ArrayBlob.from_array(slices, compress=True),
        )

    def _known_crop(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The planning grid cropped to its known cells: (origin cell, states), or None."""
        states = self.mapper.grid.states()
        box = self.mapper.grid.known_box(states)
        if box is None:
            return None
        lo, hi = box
        return lo, states[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]

    def _publish_changes(self) -> None:
        version = self.map_version
        self._refresh_grid()
        cropped = self._known_crop() if self.map_version != version else None
        if cropped is None:
            return
        full, z_indices = self.slices.changed(*cropped)
        if z_indices:
            self.slices.commit(*cropped)
            self._slices_pub.put(self._map_message(*cropped, z_indices, full=full).encode())

    def _on_query(self, query: zenoh.Query) -> None:
        self._refresh_grid()
        cropped = self._known_crop()
        if cropped is None:
            query.reply_err(b"no map yet: no frame has been integrated")
        else:
            everything = list(range(cropped[1].shape[2]))
            query.reply(
                keys.map_slices(self.settings.robot_id), self._map_message(*cropped, everything, full=True).encode()
            )
        query.drop()
