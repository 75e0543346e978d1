"""Mapper bus wiring: rgbd frames in; fused depth, map slices, snapshots out.

Queryables: `map/slices` (the whole current map, for late joiners), `map/depth?frame_id=N`
(fused depth at a recent frame's pose, on request), `map/snapshot` (save now).

Pose corrections (`pose/corrections`, a SLAM system's loop closures) revise the keyframes'
poses (keyframes.py); the map is fused again from them apart (refusion.py) while the old one is
still served, then swapped in whole on the grid's thread with a new version and published in
full: a follower has the last consistent map or the new one, never a half-moved one.
"""

import collections
import logging
import time

import cv2
import numpy as np
import zenoh

from liftnav import keys
from liftnav.bus import (
    BusCounters,
    Inbox,
    declare_presence,
    declare_publisher,
    declare_status,
    decode_or_drop,
    subscribe,
)
from liftnav.images import decode_frame_images, encode_png
from liftnav.messages import (
    STORAGE_ERROR,
    ArrayBlob,
    Detections,
    FusedDepth,
    MapMoving,
    MapSlices,
    MapView,
    PeopleSeen,
    PersonSeen,
    PoseCorrections,
    RGBDFrame,
    SplatRenderRequest,
)
from liftnav.service_runtime import handle_safely
from liftnav.state_files import WriteHealth
from services.mapper import occupancy, raycast
from services.mapper.devices import open_device
from services.mapper.frames import PreparedFrame, RecentFrame
from services.mapper.grid_worker import GridWorker
from services.mapper.keyframes import KeyframeStore
from services.mapper.mapping import Mapper
from services.mapper.people import FrameGeometry, PeopleMask
from services.mapper.refusion import refuse
from services.mapper.settings import MapperSettings
from services.mapper.slices import Box, PatchTracker, map_slices_message
from services.mapper.snapshot import load_snapshot, save_snapshot
from services.mapper.stage_timer import StageTimer
from services.mapper.versions import MapVersions

log = logging.getLogger(__name__)


class MapperService:
    def __init__(self, settings: MapperSettings, session: zenoh.Session) -> None:
        self.settings = settings
        self.session = session
        self.device = open_device(settings.device)
        self.mapper = Mapper.from_settings(settings)
        occupancy.warm_up()
        raycast.warm_up()
        resumed_version = 0
        self.snapshots_set_aside = 0
        self._beyond_warned = 0  # blocks_beyond_bounds when last logged
        self.snapshot_writes = WriteHealth("map snapshot", settings.snapshot_dir)
        if settings.snapshot_dir is not None:
            resumed = load_snapshot(settings.snapshot_dir, self.mapper)
            resumed_version = resumed.version or 0
            self.snapshots_set_aside = len(resumed.set_aside)
            if resumed.version is not None:
                log.info("resumed the map of %s from %s: version %d, %d frames integrated", settings.robot_id,
                         settings.snapshot_dir, resumed.version, self.mapper.frames_integrated)  # fmt: skip
        self.versions = MapVersions(settings.snapshot_dir, resumed=resumed_version)  # never back in time
        self.map_version = self.versions.current
        self.counters = BusCounters()
        self.timer = StageTimer()
        self.inbox = Inbox({"frame": settings.frame_queue, "detections": 64, "slices": 16, "depth": 16, "snapshot": 4,
                            "view": 4, "corrections": 16})  # fmt: skip
        self.keyframes = KeyframeStore(settings.keyframe_params())
        self.corrections = {"received": 0, "applied": 0, "keyframes_moved": 0, "last_refusion_s": None,
                            "last_max_shift_m": None}  # fmt: skip
        self.people = PeopleMask(settings.people_params(), settings.robot_id)
        self.patches = PatchTracker()
        self.recent: collections.OrderedDict[int, RecentFrame] = collections.OrderedDict()
        self.bytes_published = 0
        self._last_carve_ns = -(10**18)
        self.voxels_cleared = 0  # seen through: what stood there has gone (Mapper.clear_seen_through)
        self._seen_through: collections.deque = collections.deque()  # (candidates, camera) from the grid's thread
        self.grid_worker = GridWorker(self.timer)
        self.newest_frame_stamp_ns = 0  # of the last frame integrated (its body job queued)
        self.grid_frames_through_ns = 0  # of the newest frame the planning grid holds
        self._slices_pub = self._depth_pub = self._people_pub = self._moving_pub = None
        self._people_said = False  # the last PeopleSeen held someone

    def run(self, stop) -> None:
        robot = self.settings.robot_id
        declared = [
            subscribe(self.session, keys.rgbd(robot), RGBDFrame, self._on_rgbd, self.counters),
            subscribe(
                self.session,
                keys.pose_corrections(robot),
                PoseCorrections,
                lambda _key, message: self.inbox.put("corrections", message),
                self.counters,
            ),  # fmt: skip
            *(
                self.session.declare_queryable(key, lambda q, kind=kind: self.inbox.put(kind, q))
                for kind, key in (
                    ("slices", keys.map_slices(robot)),
                    ("depth", keys.fused_depth(robot)),
                    ("snapshot", keys.map_snapshot(robot)),
                    ("view", keys.map_view(robot)),
                )
            ),
            declare_status(self.session, "mapper", self.status),
        ]
        if self.people.enabled:  # the detector's boxes say which pixels are people's (people.py)
            on_detections = lambda _key, detections: self.inbox.put("detections", detections)  # noqa: E731
            declared.append(subscribe(self.session, keys.detections(robot), Detections, on_detections, self.counters))
        self.declare_publishers()
        declared += [self._slices_pub, self._depth_pub, self._people_pub, self._moving_pub,
                     declare_presence(self.session, "mapper")]  # fmt: skip
        log.info(
            "mapper for %s ready (voxel %.3f m, planning cell %.3f m, device %s, map version %d)",
            robot,
            self.settings.voxel_size_m,
            self.settings.planning_cell_m,
            self.settings.device,
            self.map_version,
        )
        handlers = {
            "frame": self.offer_frame,
            "detections": lambda d: self._fuse(self.people.offer_detections(d)),
            "slices": self._answer_slices,
            "depth": self._answer_depth,
            "snapshot": self._answer_snapshot,
            "view": self._answer_view,
            "corrections": self.apply_corrections,
        }
        next_publish = next_snapshot = time.monotonic()
        try:
            while not stop.is_set():
                item = self.inbox.get(timeout_s=0.05)
                if item is not None and not handle_safely(handlers[item[0]], item[1], what=f"a {item[0]} item"):
                    self.counters.count("dropped", f"{keys.PREFIX}/{self.settings.robot_id}/{item[0]}")
                self._fuse(self.people.due())
                self.apply_clears()
                now = time.monotonic()
                if now >= next_publish:
                    next_publish = now + 1.0 / self.settings.publish_rate_hz
                    self.publish_changes()
                if (
                    self.settings.snapshot_dir is not None
                    and self.settings.snapshot_interval_s > 0
                    and now >= next_snapshot + self.settings.snapshot_interval_s
                ):
                    next_snapshot = now
                    self.save_snapshot()
        finally:
            self._fuse(self.people.flush())
            if self.settings.snapshot_dir is not None and self.mapper.frames_integrated:
                self.save_snapshot()
            self.close()
            for entity in declared:
                entity.undeclare()

    def close(self) -> None:
        self.grid_worker.close()

    def declare_publishers(self) -> None:
        self._slices_pub = declare_publisher(self.session, keys.map_slices(self.settings.robot_id))
        self._depth_pub = declare_publisher(self.session, keys.fused_depth(self.settings.robot_id))
        self._people_pub = declare_publisher(self.session, keys.people(self.settings.robot_id))
        self._moving_pub = declare_publisher(self.session, keys.map_moving(self.settings.robot_id))

    def status(self) -> dict:
        return {
            "robot_id": self.settings.robot_id,
            "robot_descriptions": {self.settings.robot_id: self.settings.robot_description().model_dump()},
            "device": self.device.kind,
            "device_name": self.device.name,
            "map_version": self.map_version,
            "frames_integrated": self.mapper.frames_integrated,
            "frames_coalesced": self.inbox.dropped["frame"],
            "people": {"labels": list(self.people.params.labels), **self.people.counts.as_dict()},
            "voxels_cleared": self.voxels_cleared,
            "keyframes": len(self.keyframes),
            "keyframe_bytes": self.keyframes.nbytes,
            "keyframes_thinned": self.keyframes.thinned,
            "pose_corrections": dict(self.corrections),
            "active_blocks": self.mapper.tsdf.active_block_count(),
            "block_capacity": self.mapper.tsdf.capacity_blocks(),
            "bounds_m": [list(self.settings.bounds_min_m), list(self.settings.bounds_max_m)],
            "blocks_beyond_bounds": self.mapper.grid.blocks_beyond_bounds,
            "snapshots_set_aside": self.snapshots_set_aside,
            "snapshot_error": self.snapshot_writes.error,
            "snapshot_failures": self.snapshot_writes.failures,
            "version_reservation_error": self.versions.writes.error,
            "stage_ms": self.timer.mean_ms(),
            **self.counters.as_dict(),
        }

    def _put(self, publisher, payload: bytes) -> None:
        with self.timer.stage("publish"):
            publisher.put(payload)
        self.bytes_published += len(payload)

    def prepare(self, frame: RGBDFrame) -> PreparedFrame | None:
        """The frame with decoded images, or None after logging and counting a bad one."""
        try:
            with self.timer.stage("decode"):
                depth, color = decode_frame_images(frame, with_color=self.settings.integrate_color)
        except ValueError as exc:
            key = keys.rgbd(frame.robot_id)
            self.counters.count("dropped", key)
            log.warning("dropped frame %d on %s: %s", frame.frame_id, key, exc)
            return None
        return PreparedFrame(frame, depth, color)

    def _on_rgbd(self, _key: str, frame: RGBDFrame) -> None:
        prepared = self.prepare(frame)
        if prepared is not None:
            self.inbox.put("frame", prepared)

    def offer_frame(self, prepared: PreparedFrame) -> None:
        """A frame in: fused once its detections say where people are (people.py), or at once."""
        frame = prepared.frame
        geometry = FrameGeometry(prepared.depth, frame.depth_scale_per_m, frame.intrinsics.matrix(),
                                 np.asarray(frame.world_from_camera))  # fmt: skip
        self._fuse(self.people.offer_frame(frame.frame_id, frame.stamp_ns, geometry, prepared))

    def _find_seen_through(self, depth, depth_scale_per_m, camera_matrix, world_from_camera) -> None:
        candidates = self.mapper.seen_through_candidates(depth, depth_scale_per_m, camera_matrix, world_from_camera)
        if len(candidates):
            self._seen_through.append((candidates, world_from_camera[:3, 3]))  # a deque: no lock needed

    def apply_clears(self) -> None:
        """Clears from the TSDF what the grid's thread found seen through (the TSDF's thread's part)."""
        while self._seen_through:
            candidates, camera_world_m = self._seen_through.popleft()
            with self.timer.stage("clear"):
                self.voxels_cleared += self.mapper.clear_seen_through(candidates, camera_world_m)

    def _fuse(self, ready) -> None:
        for prepared, person_pixels in ready:
            handle_safely(lambda item: self.handle_frame(*item), (prepared, person_pixels), what="a frame")
        for phantom in self.people.take_phantoms():  # people fused before they were found
            with self.timer.stage("clear"):
                cleared = self.mapper.clear_phantom(phantom.depth, phantom.depth_scale_per_m, phantom.camera_matrix,
                                                    phantom.world_from_camera)  # fmt: skip
            self.voxels_cleared += cleared
            log.debug("a person fused before they were found: %d pixels, %d voxels unfused",
                      np.count_nonzero(phantom.depth), cleared)  # fmt: skip
        if ready and self._people_pub is not None:
            self._publish_people(max(prepared.frame.stamp_ns for prepared, _ in ready))

    def _publish_people(self, stamp_ns: int) -> None:
        """The people seen about the newest frame fused, for the planner; once more when none is."""
        seen = self.people.seen_at(stamp_ns)
        if not seen and not self._people_said:
            return
        people = [PersonSeen(centre_world_m=tuple(p.centre_at(stamp_ns).tolist()), radius_m=p.radius_m,
                             z_range_m=p.z_range_m, stamp_ns=p.stamp_ns) for p in seen]  # fmt: skip
        message = PeopleSeen(robot_id=self.settings.robot_id, stamp_ns=stamp_ns, people=people)
        self._put(self._people_pub, message.encode())
        self._people_said = bool(seen)

    def handle_frame(self, prepared: PreparedFrame, person_pixels: np.ndarray | None = None) -> None:
        """Fuses a frame, without the pixels of the people in it (a mask, or None)."""
        frame, depth, color = prepared.frame, prepared.depth, prepared.color
        if person_pixels is not None:
            depth = np.where(person_pixels, 0, depth).astype(depth.dtype)
        camera_matrix = frame.intrinsics.matrix()
        world_from_camera = np.asarray(frame.world_from_camera)
        with self.timer.stage("integrate"):
            self.mapper.integrate_frame(
                depth, frame.depth_scale_per_m, camera_matrix, world_from_camera, color_rgb=color
            )
        self.grid_worker.submit("body", self.mapper.clear_body, world_from_camera)
        self.newest_frame_stamp_ns = max(self.newest_frame_stamp_ns, frame.stamp_ns)
        if frame.stamp_ns - self._last_carve_ns >= 1e9 / self.settings.carve_rate_hz:
            self._last_carve_ns = frame.stamp_ns
            if self.settings.clear_seen_through:  # where to look, on the grid's thread; the TSDF's part on this one
                self.grid_worker.submit("clear_rays", self._find_seen_through, depth, frame.depth_scale_per_m,
                                        camera_matrix, world_from_camera)  # fmt: skip
            self.grid_worker.submit(
                "carve", self.mapper.carve, depth, frame.depth_scale_per_m, camera_matrix, world_from_camera
            )
        thinned = self.keyframes.thinned
        with self.timer.stage("keyframe"):
            self.keyframes.add(frame.frame_id, frame.stamp_ns, world_from_camera, camera_matrix, depth,
                               frame.depth_scale_per_m, color)  # fmt: skip
        if self.keyframes.thinned > thinned:  # never silent: a correction moves the older map at a lower density
            log.warning("the keyframe store is full (MAPPER_KEYFRAMES_MAX=%d): its older half thinned to every other "
                        "keyframe, %d dropped in all", self.keyframes.params.max_keyframes,
                        self.keyframes.thinned)  # fmt: skip
        self.recent[frame.frame_id] = RecentFrame(
            frame.stamp_ns, frame.world_from_camera, frame.intrinsics, self.mapper.last_block_keys
        )
        while len(self.recent) > self.settings.recent_frames:
            self.recent.popitem(last=False)
        if self.mapper.frames_integrated % self.settings.fused_depth_every_n == 0:
            frame_depth_mm = np.clip(np.rint(depth * (1000.0 / frame.depth_scale_per_m)), 0, 65535).astype(np.uint16)
            self._put(self._depth_pub, self.fused_depth(frame.frame_id, frame_depth_mm=frame_depth_mm).encode())

    def apply_corrections(self, message: PoseCorrections) -> None:
        """Revises the keyframes' poses, fuses the map again from them and swaps it in whole
        (the module docstring); corrections that name no keyframe kept change nothing, and say so."""
        self.corrections["received"] += 1
        applied = self.keyframes.correct(message.corrections)
        if applied.moved == 0:
            log.warning("pose corrections (%s) for %d frames named %d keyframes kept and moved none: the map is "
                        "left as it is", message.reason, len(message.corrections), applied.named)  # fmt: skip
            return
        self._fuse(self.people.flush())  # the frames waiting for detections go in first, at their poses
        self._sync()  # the version planners hold now: the one the notice names
        moving = MapMoving(robot_id=self.settings.robot_id, stamp_ns=time.time_ns(), from_version=self.map_version,
                           reason=message.reason)  # fmt: skip
        self._put(self._moving_pub, moving.encode())  # planners hold plans until the moved map comes
        refused = refuse(lambda: Mapper.from_settings(self.settings), self.keyframes.keyframes)
        self.grid_worker.submit("swap", self._swap_in, refused.mapper).result()
        self.corrections.update(applied=self.corrections["applied"] + 1,
                                keyframes_moved=self.corrections["keyframes_moved"] + applied.moved,
                                last_refusion_s=round(refused.seconds, 3),
                                last_max_shift_m=round(applied.max_shift_m, 3))  # fmt: skip
        log.info("pose corrections (%s): %d keyframes moved (%.3f m at most); the map fused again from %d keyframes "
                 "in %.2f s, map version %d", message.reason, applied.moved, applied.max_shift_m, refused.keyframes,
                 refused.seconds, self.map_version)  # fmt: skip

    def _swap_in(self, rebuilt: Mapper) -> None:
        """On the grid worker, after every job queued for the old map: the new one is the map,
        with a new version, published whole."""
        rebuilt.frames_integrated = self.mapper.frames_integrated
        self.mapper = rebuilt
        self.recent.clear()  # their blocks and poses are the old map's
        self._seen_through.clear()
        self.map_version = self.versions.next()
        self.patches = PatchTracker()
        whole = rebuilt.grid.known_box()
        if whole is not None:
            self.patches.changed(whole)
        self._publish_slices()

    def fused_depth(
        self, frame_id: int, *, stride_px: int | None = None, frame_depth_mm: np.ndarray | None = None
    ) -> FusedDepth:
        """The TSDF's depth at a recent frame's pose, with that frame's own depth (as fused) when given."""
        recent = self.recent[frame_id]
        with self.timer.stage("raycast"):
            depth_m = self.mapper.tsdf.raycast_depth(
                recent.block_keys,
                recent.intrinsics.matrix(),
                np.asarray(recent.world_from_camera),
                recent.intrinsics.width_px,
                recent.intrinsics.height_px,
                stride_px=stride_px or self.settings.fused_depth_stride_px,
            )
        return FusedDepth(
            robot_id=self.settings.robot_id,
            frame_id=frame_id,
            stamp_ns=recent.stamp_ns,
            world_from_camera=recent.world_from_camera,
            intrinsics=recent.intrinsics,
            depth_m=ArrayBlob.from_array(depth_m),  # float depth barely compresses, and zlib took 20 ms
            frame_depth_mm=None if frame_depth_mm is None else ArrayBlob.from_array(frame_depth_mm),
        )

    def _update_grid(self, blocks, publish: bool | None, frames_through_ns: int) -> None:
        """On the grid worker: fold fused blocks into the grid, then publish what changed. The
        worker runs jobs in order, so the body and carve jobs of every frame integrated before
        `blocks` were taken have run: the grid holds the frames through frames_through_ns."""
        with self.timer.stage("grid_blocks"):
            self.mapper.grid.update_blocks(*blocks)
        self.grid_frames_through_ns = max(self.grid_frames_through_ns, frames_through_ns)
        beyond = self.mapper.grid.blocks_beyond_bounds
        if beyond > 2 * self._beyond_warned:  # never a silent cut: said at once, and again as it doubles
            self._beyond_warned = beyond
            log.warning("%d fused TSDF blocks reach beyond the planning grid's bounds %s .. %s m: the planner cannot "
                        "use that part of the map; widen MAPPER_BOUNDS_MIN_M / MAPPER_BOUNDS_MAX_M", beyond,
                        list(self.settings.bounds_min_m), list(self.settings.bounds_max_m))  # fmt: skip
        with self.timer.stage("grid_refresh"):
            changed = self.mapper.grid.refresh()
        if changed is not None:
            self.map_version = self.versions.next()
            self.patches.changed(changed)
        if publish:
            with self.timer.stage("grid_publish"):
                self._publish_slices()

    def _sync(self) -> None:
        """Brings the whole planning grid up to date now and waits for it (queries, snapshots)."""
        blocks = self.mapper.take_dirty_blocks()
        self.grid_worker.submit("slicing", self._update_grid, blocks, None, self.newest_frame_stamp_ns).result()

    def _map_message(self, crop: Box, patch: Box, *, full: bool) -> MapSlices:
        return map_slices_message(
            self.mapper.grid, crop, patch, robot_id=self.settings.robot_id, map_version=self.map_version, full=full,
            frames_through_stamp_ns=self.grid_frames_through_ns,
        )  # fmt: skip

    def publish_changes(self) -> None:
        """Publishes the cells that changed, from the grid worker; skipped while the last such
        job has not run (they coalesce: the next one takes every block fused meanwhile)."""
        if self.grid_worker.busy("slicing"):
            return
        blocks = self.mapper.take_dirty_blocks()
        self.grid_worker.submit("slicing", self._update_grid, blocks, True, self.newest_frame_stamp_ns)

    def _publish_slices(self) -> None:
        patch = self.patches.next_patch(self.mapper.grid)
        if patch is None:
            return
        crop, box, full = patch
        self._put(self._slices_pub, self._map_message(crop, box, full=full).encode())
        self.patches.published(crop)

    def _answer_slices(self, query: zenoh.Query) -> None:
        self._sync()
        crop = self.mapper.grid.known_box()
        if crop is None:
            query.reply_err(b"no map yet: no frame has been integrated")
        else:
            query.reply(keys.map_slices(self.settings.robot_id), self._map_message(crop, crop, full=True).encode())
        query.drop()

    def _answer_depth(self, query: zenoh.Query) -> None:
        requested = query.parameters.get("frame_id")
        frame_id = int(requested) if requested and requested.isdigit() else next(reversed(self.recent), None)
        if frame_id not in self.recent:
            query.reply_err(f"frame {requested} is not among the {len(self.recent)} most recent frames".encode())
        else:
            query.reply(keys.fused_depth(self.settings.robot_id), self.fused_depth(frame_id).encode())
        query.drop()

    def _answer_view(self, query: zenoh.Query) -> None:
        """The TSDF's fused colour from the pose asked (the photo view where no splatter runs)."""
        payload = query.payload.to_bytes() if query.payload is not None else b""
        request = decode_or_drop(payload, SplatRenderRequest, keys.map_view(self.settings.robot_id), self.counters)
        if request is None:
            query.reply_err(b"not a SplatRenderRequest: give a camera pose and intrinsics")
        elif not self.mapper.frames_integrated:
            query.reply_err(b"no map yet: no frame has been integrated")
        else:
            started = time.perf_counter()
            intrinsics = request.intrinsics
            rgb = self.mapper.tsdf.raycast_color(intrinsics.matrix(), np.asarray(request.world_from_camera),
                                                 intrinsics.width_px, intrinsics.height_px)  # fmt: skip
            view = MapView(robot_id=self.settings.robot_id, render_ms=(time.perf_counter() - started) * 1000,
                           color_png=encode_png(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)))  # fmt: skip
            query.reply(keys.map_view(self.settings.robot_id), view.encode())
        query.drop()

    def save_snapshot(self):
        """The snapshot's path, or None when it could not be written (disk full, read-only): an
        error in the status and the log, the map served from memory, the next interval retries."""
        self._sync()
        started = time.monotonic()
        try:
            path = save_snapshot(self.settings.snapshot_dir, self.mapper, map_version=self.map_version)
        except OSError as exc:
            self.snapshot_writes.failed(exc)
            return None
        self.snapshot_writes.succeeded()
        log.info("saved the map to %s in %.2f s", path, time.monotonic() - started)
        return path

    def _answer_snapshot(self, query: zenoh.Query) -> None:
        if self.settings.snapshot_dir is None:
            query.reply_err(b"snapshots are off: set MAPPER_SNAPSHOT_DIR")
        elif (path := self.save_snapshot()) is None:
            query.reply_err(f"{STORAGE_ERROR}{self.snapshot_writes.error}".encode())
        else:
            query.reply(keys.map_snapshot(self.settings.robot_id), str(path).encode())
        query.drop()
