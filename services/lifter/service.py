"""Lifter bus wiring: detections + fused depth in; the object registry out (published on
change, and answered on query with an optional `label` filter: `.../objects?label=tv`), each of
its changes (keys.object_changes) and one object's record of them (`objects/history?id=3`).

People are never lifted, and the fused depth under a person's mask (or box) is blanked before the frame is
weighed: the map holds the room behind them (the mapper keeps people out of it), but the image
shows the person, so what stands behind one is neither detected nor missed there."""

import logging
import sqlite3
import time

import numpy as np
import zenoh

from liftnav import keys
from liftnav.bus import BusCounters, Inbox, declare_presence, declare_publisher, declare_status, subscribe
from liftnav.masks import full_mask
from liftnav.messages import (
    Detections,
    EvidenceRules,
    FusedDepth,
    ObjectChange,
    ObjectHistory,
    ObjectList,
    PoseCorrections,
)
from liftnav.service_runtime import handle_safely
from liftnav.state_files import WriteHealth
from services.lifter.changes import ChangeLog
from services.lifter.evidence import describe, registry_params_for
from services.lifter.frame_join import FrameJoiner
from services.lifter.lifting import CameraView, lift_detections
from services.lifter.pose_track import PoseTrack
from services.lifter.queries import ObjectQuery
from services.lifter.registry import ObjectRegistry
from services.lifter.settings import LifterSettings
from services.lifter.store import RegistryStore

log = logging.getLogger(__name__)


class LifterService:
    def __init__(self, settings: LifterSettings, session: zenoh.Session) -> None:
        self.settings = settings
        self.session = session
        self.own_params = settings.registry
        self.registry = ObjectRegistry(self.own_params)
        self.evidence: EvidenceRules | None = None  # the detector model's rules now in force
        self.store = None
        self.registry_files_set_aside = 0
        self.registry_writes = WriteHealth("object registry", settings.registry_path)
        self.changes = ChangeLog()
        self._unsaved_changes: list[ObjectChange] = []
        if settings.registry_path is not None:
            self._open_store()
        self.joiner = FrameJoiner(settings.max_pending_frames)
        self._count_instances()
        self.counters = BusCounters()
        self.detections_not_lifted = 0  # too few inner mask pixels with fused depth (lifting.lift_pixels)
        self.people_not_lifted = 0  # detections of people_labels: never objects of the registry
        self.frames_joined = 0  # frames whose detections and fused depth were weighed together
        self.inbox = Inbox({"detections": 64, "depth": 64, "query": 16, "corrections": 16})
        self.poses = PoseTrack()  # what each frame was lifted at: what a pose correction moves
        self.corrections = {"received": 0, "applied": 0, "observations_moved": 0}

    def run(self, stop) -> None:
        robot = self.settings.robot_id
        declared = [
            subscribe(
                self.session,
                keys.detections(robot),
                Detections,
                lambda _k, m: self.inbox.put("detections", m),
                self.counters,
            ),
            subscribe(
                self.session,
                keys.fused_depth(robot),
                FusedDepth,
                lambda _k, m: self.inbox.put("depth", m),
                self.counters,
            ),
            subscribe(
                self.session,
                keys.pose_corrections(robot),
                PoseCorrections,
                lambda _k, m: self.inbox.put("corrections", m),
                self.counters,
            ),
            self.session.declare_queryable(keys.objects(robot), lambda q: self.inbox.put("query", q)),
            self.session.declare_queryable(keys.object_history(robot), lambda q: self.inbox.put("query", q)),
        ]
        self._objects_pub = declare_publisher(self.session, keys.objects(robot))
        self._changes_pub = declare_publisher(self.session, keys.object_changes(robot))
        declared += [
            self._objects_pub,
            self._changes_pub,
            declare_status(self.session, "lifter", self.status),
            declare_presence(self.session, "lifter"),
        ]
        log.info("lifter for %s ready", robot)
        try:
            last_data = time.monotonic()
            while not stop.is_set():
                item = self.inbox.get(timeout_s=0.25)
                if item is not None:
                    handle_safely(self._on_item, item, what=f"a {item[0]} item")
                    if item[0] != "query":
                        last_data = time.monotonic()
                if time.monotonic() - last_data > 0.5 and self.registry.flush():
                    # The stream paused: cluster the observations still waiting for a batch.
                    self._publish_registry()
        finally:
            for entity in declared:
                entity.undeclare()
            if self.store is not None:
                self.store.close()

    def status(self) -> dict:
        return {
            "robot_id": self.settings.robot_id,
            "device": "CPU",
            "instances": self._instance_count,
            "candidates": self._candidate_count,
            "objects_faded": self.registry.faded,
            "object_changes": len(self.changes),
            "candidates_rejected": self.registry.rejected,
            "detections_not_lifted": self.detections_not_lifted,
            "people_not_lifted": self.people_not_lifted,
            "frames_joined": self.frames_joined,
            "pose_corrections": dict(self.corrections),
            "registry_version": self.registry.version,
            "stale_frames": self.joiner.stale,
            "persistent": self.settings.registry_path is not None,
            "registry_files_set_aside": self.registry_files_set_aside,
            "registry_write_error": self.registry_writes.error,
            "registry_write_failures": self.registry_writes.failures,
            **self.counters.as_dict(),
        }

    def _on_item(self, item) -> None:
        kind, message = item
        if kind == "query":
            self._on_query(message)
            return
        if kind == "corrections":
            self._follow_corrections(message)
            return
        if kind == "depth":
            self.poses.add(message.frame_id, message.stamp_ns, message.world_from_camera)
        joined = self.joiner.add_detections(message) if kind == "detections" else self.joiner.add_depth(message)
        if joined is not None:
            self._lift(*joined)

    def _follow_corrections(self, message: PoseCorrections) -> None:
        """Moves the observations (and with them the objects) of the frames a SLAM system's
        correction moved (registry.follow_corrections); ids stay."""
        self.corrections["received"] += 1
        self.registry.flush()  # what waits for a batch is clustered at the poses it was lifted at first
        deltas = self.poses.deltas(message.corrections)
        if not len(deltas):
            log.warning("pose corrections (%s) for %d frames name none this lifter lifted: the objects stay",
                        message.reason, len(message.corrections))  # fmt: skip
            return
        moved = self.registry.follow_corrections(deltas)
        self.corrections["applied"] += 1
        self.corrections["observations_moved"] += moved
        log.info("pose corrections (%s): %d of %d frames known here, %d observations moved with them", message.reason,
                 len(deltas), len(message.corrections), moved)  # fmt: skip
        if moved:
            self._publish_registry()

    def _follow_evidence(self, detections: Detections) -> None:
        """The registry's evidence rules follow the detector's model (evidence.py)."""
        if detections.evidence == self.evidence:
            return
        self.evidence = detections.evidence
        operator = set(self.settings.registry.model_fields_set)
        self.registry.params = registry_params_for(self.own_params, self.evidence, operator)
        log.warning(
            "registry evidence for the %s detector: %s",
            detections.backend,
            describe(self.registry.params, self.evidence, operator),
        )

    def _lift(self, detections: Detections, depth: FusedDepth) -> None:
        key = keys.detections(detections.robot_id)
        self._follow_evidence(detections)
        people = [d for d in detections.detections if d.label in self.settings.people_labels]
        if people:  # never lifted
            self.people_not_lifted += len(people)
            kept = [d for d in detections.detections if d.label not in self.settings.people_labels]
            detections = detections.model_copy(update={"detections": kept})
        try:
            depth_m = depth.depth_m.to_array()
            frame_depth_m = None if depth.frame_depth_mm is None else depth.frame_depth_mm.to_array() / 1000.0
            for name, array in (("fused depth", depth_m), ("the frame's depth", frame_depth_m)):
                if array is not None and array.shape != (detections.height_px, detections.width_px):
                    raise ValueError(f"{name} {array.shape} does not match the detections' image")
            if people:  # their pixels (their masks, or boxes) say nothing of what stands behind
                depth_m = depth_m.copy()
                frame_depth_m = None if frame_depth_m is None else frame_depth_m.copy()
                for person in people:
                    pixels = full_mask(person.mask, person.box_xyxy_px, detections.width_px, detections.height_px)
                    depth_m[pixels] = 0
                    if frame_depth_m is not None:
                        frame_depth_m[pixels] = 0
            masks = [
                full_mask(d.mask, d.box_xyxy_px, detections.width_px, detections.height_px)
                for d in detections.detections
            ]
        except ValueError as exc:
            self.counters.count("dropped", key)
            log.warning("dropped detections of frame %d on %s: %s", detections.frame_id, key, exc)
            return
        view = CameraView(detections.stamp_ns, depth_m, depth.intrinsics.matrix(), np.asarray(depth.world_from_camera),
                          frame_depth_m=frame_depth_m)  # fmt: skip
        observations = lift_detections(
            ((d.label, d.score, mask, d.mask is None) for d, mask in zip(detections.detections, masks)),
            view,
            min_pixels=self.settings.min_pixels,
        )
        if len(observations) < len(detections.detections):
            self.detections_not_lifted += len(detections.detections) - len(observations)
            log.debug(
                "frame %d on %s: %d of %d detections not lifted (fewer than %d inner mask pixels with fused depth)",
                detections.frame_id,
                key,
                len(detections.detections) - len(observations),
                len(detections.detections),
                self.settings.min_pixels,
            )
        changed = self.registry.add(observations, view)
        self.frames_joined += 1
        if changed:
            self._publish_registry()

    def _object_list(self, query: ObjectQuery | None = None) -> ObjectList:
        objects = [i.message() for i in (query or ObjectQuery()).select(self.registry.instances())]
        return ObjectList(robot_id=self.settings.robot_id, version=self.registry.version, objects=objects)

    def _on_query(self, query: zenoh.Query) -> None:
        robot = self.settings.robot_id
        try:
            if str(query.key_expr) == keys.object_history(robot):
                reply = self._history(query.parameters.get("id"))
            else:
                reply = self._object_list(ObjectQuery.parse(query.parameters.get))
        except ValueError as exc:
            query.reply_err(str(exc).encode())
        else:
            query.reply(query.key_expr, reply.encode())
        query.drop()

    def _history(self, object_id: str | None) -> ObjectHistory:
        """One object's changes; ValueError with a sentence for an id not given, not a number, or
        one this registry never held."""
        if object_id is None or not object_id.isdigit():
            raise ValueError(f"id={object_id!r}: give the object's id, a whole number (objects/history?id=3)")
        changes = self.changes.of(int(object_id))
        if changes is None:
            held = ", ".join(str(i.id) for i in self.registry.instances()) or "none yet"
            raise ValueError(f"robot {self.settings.robot_id!r} never held object {object_id}; its objects: {held}")
        return ObjectHistory(robot_id=self.settings.robot_id, object_id=int(object_id), changes=changes)

    def _publish_registry(self) -> None:
        self._count_instances()
        changes = [c.message(self.settings.robot_id) for c in self.registry.new_changes]
        self.registry.new_changes.clear()
        if self.settings.registry_path is not None:
            self._save_registry(changes)  # committed before anyone hears of it, when the disk allows
        self._objects_pub.put(self._object_list().encode())
        for change in changes:
            self.changes.add(change)
            self._changes_pub.put(change.encode())

    def _count_instances(self) -> None:
        """What status() reports from the bus thread."""
        self._instance_count = len(self.registry.instances())
        self._candidate_count = len(self.registry.clusters()) - self._instance_count

    def _open_store(self) -> None:
        """The registry's file, its contents loaded. One that cannot be opened for writing (a
        read-only disk) is read as it is, when it can be, and opened again with the next change."""
        path = self.settings.registry_path
        try:
            self.store, count, moved = RegistryStore.open(path, self.registry)
        except (sqlite3.OperationalError, OSError) as exc:  # not damaged: it cannot be opened to write
            self.registry_writes.failed(exc)
            try:
                count = RegistryStore.load_read_only(path, self.registry)
            except sqlite3.Error as read_exc:
                log.error("could not read the object registry %s either (%s); starting an empty one", path, read_exc)
                return
            log.info("registry of %d instances read from %s, which cannot be written yet", count, path)
            return
        self.registry_files_set_aside += int(moved is not None)
        for change in self.store.changes():
            self.changes.add(change)
        log.info("registry of %d instances (%d changes on record) loaded from %s", count, len(self.changes), path)

    def _save_registry(self, changes: list[ObjectChange]) -> None:
        """A failing write (read-only file, disk full) is an error in the status, not a crash: the
        registry goes on in memory and its unsaved observations and changes are written with the
        next change."""
        self._unsaved_changes += changes
        try:
            if self.store is None:  # it could not be opened: the registry in memory is the newer
                self.store = RegistryStore(self.settings.registry_path)
            self.store.save(self.registry, self._unsaved_changes)
        except (sqlite3.Error, OSError) as exc:
            self.registry_writes.failed(exc)
            return
        self._unsaved_changes = []
        self.registry_writes.succeeded()
