"""People kept out of the static map (nvblox's `people` mode, from the detector's boxes and masks).

A frame waits, at most `wait_s`, for the detections of its own frame. Then every person detected
in it has its pixels removed from the frame's depth before it is fused: its mask, dilated, where
the detection has one, else its box cut to the depths within `depth_gate_m` of the person's (the
median depth of the box's middle). Each person removed is kept for `carry_s` as the upright
cylinder their pixels fill in the world, and a frame also loses the pixels that fall in a kept
cylinder, widened by `margin_m` and by how far a person walks (`speed_m_s`) in the time between;
a person whose walk is known (the same person kept in a frame before) is kept for `predict_s`,
carried along it and widened by `predicted_spread_m_s` a second instead:
a detector misses a person now and then, and skips frames when it is paced. Being in the world,
a kept person holds wherever the camera has turned since. With people about, a frame also waits
(at most `lookahead_s`) for the next frame's detections, so that one missed here is kept from
there. A person found in a frame after one already fused (the detector missed them where they
first showed) is a phantom there: those pixels are handed back (take_phantoms) for the mapper
to unfuse. A frame whose detector answered a later frame was skipped by it and
goes at once, with the people kept.

While no detections arrive (none for `silent_after_s`: the detector is down, or not deployed)
frames go as they come, unmasked, and the log says so once; when detections come back it says so.
"""

import collections
import dataclasses
import functools
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np

from liftnav.masks import dilated, full_mask, integer_box
from liftnav.messages import Detection, Detections

log = logging.getLogger(__name__)

MIN_PERSON_PX = 20  # fewer: too little of a person to keep as a cylinder
PHANTOM_ABOVE_FLOOR_M = 0.06  # a phantom (people.py) is unfused from this far above the floor under them
PHANTOM_ABOVE_HEAD_M = 0.15  # ... to this far above the highest seen (the top of the head is trimmed off it)
PHANTOM_MARGIN_M = 0.1  # ... and this far beyond their radius (the outer twentieth each side is trimmed too)
MIN_RADIUS_M = 0.1  # a kept person's cylinder at least (a sliver of them seen edge on)
MAX_RADIUS_M = 0.45  # a kept person's cylinder at most (arms out); more is a mask's stray pixels
VELOCITY_GAP_S = 0.5  # a person's walk is taken from the same person kept at most this long before
MAX_SPEED_M_S = 2.0  # a walk faster than this is a mismatch, capped
PERSON_TALL_M = 2.0  # a kept person spans this much height, from what was seen of them up or down
BODY_DEPTH_M = 0.3  # a person's pixels lie this close to their median depth: the rest is behind them
BODY_EDGE_M = 0.1  # neighbouring pixels whose depths differ more lie on two surfaces (a body, the wall behind)


@dataclass(frozen=True)
class PeopleParams:
    labels: tuple[str, ...] = ("person",)  # none: people are fused like everything else
    wait_s: float = 1.0
    carry_s: float = 0.3
    predict_s: float = 1.0  # a person whose walk is known is kept this long, carried along it
    predicted_spread_m_s: float = 0.5  # how far off the prediction may grow, a second on
    lookahead_s: float = 0.2  # with people about, a frame waits this long for the next frame's detections
    depth_gate_m: float = 0.6
    margin_m: float = 0.15
    speed_m_s: float = 1.5  # a brisk walk
    silent_after_s: float = 5.0


@dataclass(frozen=True)
class FrameGeometry:
    """What a frame's depth needs to become world points."""

    depth: np.ndarray  # (H, W) raw depth (uint16), 0 where none
    depth_scale_per_m: float
    camera_matrix: np.ndarray
    world_from_camera: np.ndarray

    @functools.cached_property
    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """(H, W, 3) world points of the pixels, and the (H, W) mask of those with depth (once)."""
        height, width = self.depth.shape
        z = self.depth.astype(np.float32) / np.float32(self.depth_scale_per_m)
        v, u = np.mgrid[0:height, 0:width].astype(np.float32)
        k = self.camera_matrix
        camera = np.stack([(u - k[0, 2]) / k[0, 0] * z, (v - k[1, 2]) / k[1, 1] * z, z], axis=-1)
        rotation, origin = self.world_from_camera[:3, :3].astype(np.float32), self.world_from_camera[:3, 3]
        return camera @ rotation.T + origin.astype(np.float32), z > 0


@dataclass(frozen=True)
class KeptPerson:
    """A person removed from a frame, as the upright cylinder their pixels filled (world frame)."""

    stamp_ns: int
    centre_xy_m: np.ndarray
    radius_m: float
    z_range_m: tuple[float, float]
    velocity_xy_m_s: np.ndarray | None = None  # from the same person in a frame before (None: not known)

    def centre_at(self, stamp_ns: int) -> np.ndarray:
        """Where they stand at stamp_ns: walked on at their velocity, where it is known."""
        if self.velocity_xy_m_s is None:
            return self.centre_xy_m
        return self.centre_xy_m + self.velocity_xy_m_s * (stamp_ns - self.stamp_ns) / 1e9


@dataclass
class _Held:
    frame_id: int
    stamp_ns: int
    item: object  # what the caller fuses: a PreparedFrame
    geometry: FrameGeometry
    deadline_s: float
    own_pixels: np.ndarray | None = None  # its own people's pixels, once its detections came
    resolved_s: float | None = None  # when they came


@dataclass
class PeopleCounts:
    frames_masked: int = 0  # frames that had a person's pixels removed
    pixels_masked: int = 0
    frames_waited_out: int = 0  # fused after wait_s without their own detections
    frames_unmasked: int = 0  # fused while the detector was silent
    detections_seen: int = 0
    people_seen: int = 0
    phantom_pixels: int = 0  # fused before their person was found in a later frame: cleared then

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class PeopleMask:
    """Holds frames for their detections; what is ready comes back as (item, person_mask or None)."""

    params: PeopleParams
    robot_id: str
    clock: Callable[[], float] = time.monotonic
    counts: PeopleCounts = field(default_factory=PeopleCounts)

    def __post_init__(self) -> None:
        self._held: collections.deque[_Held] = collections.deque()
        self._own: dict[int, tuple[int, list[Detection]]] = {}  # frame id -> (stamp, its people), lately
        self._kept: collections.deque[KeptPerson] = collections.deque()
        self._fused: collections.deque[tuple[int, FrameGeometry, np.ndarray | None]] = collections.deque()
        self._phantoms: list[FrameGeometry] = []  # a frame's depth at a person's pixels: fused, then found
        self._last_detections_s: float | None = None  # none: no frame and no detection yet
        self._newest_answered_ns = 0  # the stamp of the newest frame the detector answered
        self._silent = False

    @property
    def enabled(self) -> bool:
        return bool(self.params.labels)

    def offer_frame(self, frame_id: int, stamp_ns: int, geometry: FrameGeometry, item):
        """A frame in; the frames ready now (this one at once when masking is off or the detector silent)."""
        now = self.clock()
        if not self.enabled:
            return [(item, None)]
        if self._last_detections_s is None:
            self._last_detections_s = now  # the detector's grace period starts with the first frame
        if now - self._last_detections_s > self.params.silent_after_s:
            if not self._silent:
                log.warning("no detections for %s in %.0f s: frames are fused as they come, people not masked out "
                            "(is the detector running?)", self.robot_id, self.params.silent_after_s)  # fmt: skip
                self._silent = True
            ready = self._release(lambda held: True)
            self.counts.frames_unmasked += 1
            return [*ready, (item, None)]
        self._held.append(_Held(frame_id, stamp_ns, item, geometry, now + self.params.wait_s))
        return self._release(self._answered)

    def offer_detections(self, detections: Detections):
        """A frame's detections in; the frames ready now."""
        self.counts.detections_seen += 1
        self._last_detections_s = self.clock()
        if self._silent:
            log.warning("detections for %s again: people are masked out of the map", self.robot_id)
            self._silent = False
        people = [d for d in detections.detections if d.label in self.params.labels]
        self.counts.people_seen += len(people)
        self._newest_answered_ns = max(self._newest_answered_ns, detections.stamp_ns)
        self._own[detections.frame_id] = (detections.stamp_ns, people)  # its frame may not be here yet
        kept_ns = detections.stamp_ns - int(max(self.params.wait_s, self.params.silent_after_s) * 1e9)
        for frame_id in [f for f, (stamp, _) in self._own.items() if stamp < kept_ns]:
            del self._own[frame_id]
        return self._release(self._answered)

    def due(self):
        """The frames whose wait (or look-ahead) is over."""
        now = self.clock()
        return self._release(lambda held: now >= held.deadline_s or self._answered(held), waited_out=True)

    def flush(self):
        """Every frame held (at shutdown)."""
        return self._release(lambda held: True)

    def _answered(self, held: _Held) -> bool:
        """Its own detections came and, with people about, the next frame's too (or lookahead_s
        passed): a person the detector missed here is kept from there. Or the detector answered a
        later frame without this one (it skipped it)."""
        if held.resolved_s is None:
            return self._newest_answered_ns > held.stamp_ns
        later = self._newest_answered_ns > held.stamp_ns
        return later or not self._people_about(held) or self.clock() >= held.resolved_s + self.params.lookahead_s

    def _release(self, ready: Callable[[_Held], bool], *, waited_out: bool = False):
        self._resolve()
        out = []
        while self._held and ready(self._held[0]):  # in order: the map fuses frames as they came
            held = self._held.popleft()
            if waited_out and held.resolved_s is None and not self._newest_answered_ns > held.stamp_ns:
                self.counts.frames_waited_out += 1
            mask = self._person_pixels(held)
            out.append((held.item, mask))
            self._fused.append((held.stamp_ns, dataclasses.replace(held.geometry), mask))  # its points not kept
            while self._fused and self._fused[0][0] < held.stamp_ns - int(self.params.carry_s * 1e9):
                self._fused.popleft()
        return out

    def _resolve(self) -> None:
        """The held frames whose detections came: their people's pixels, and each person kept."""
        for held in self._held:
            if held.resolved_s is not None or held.frame_id not in self._own:
                continue
            people = self._own.pop(held.frame_id)[1]
            held.resolved_s = self.clock()
            if not people:
                continue
            points, valid = held.geometry.points
            depth_m = held.geometry.depth / held.geometry.depth_scale_per_m
            held.own_pixels = np.zeros(valid.shape, bool)
            for d in people:
                pixels = self._own_pixels(d, held.geometry) & valid
                held.own_pixels |= pixels
                if np.count_nonzero(pixels) >= MIN_PERSON_PX:  # kept: the pixels at the person's depth (no wall)
                    body = pixels & (np.abs(depth_m - np.median(depth_m[pixels])) <= BODY_DEPTH_M)
                    person = _cylinder(points[body], held.geometry.world_from_camera[:2, 3], held.stamp_ns)
                    person = dataclasses.replace(person, velocity_xy_m_s=self._velocity(person))
                    self._kept.append(person)
                    self._find_phantoms(person)

    def _velocity(self, person: KeptPerson) -> np.ndarray | None:
        """The walk of the person kept nearest where they would have walked to from a frame before
        (at most VELOCITY_GAP_S before, within a brisk walk of them), capped at MAX_SPEED_M_S."""
        best, best_m = None, np.inf
        for earlier in self._kept:
            dt_s = (person.stamp_ns - earlier.stamp_ns) / 1e9
            if not 0 < dt_s <= VELOCITY_GAP_S:
                continue
            away_m = float(np.linalg.norm(person.centre_xy_m - earlier.centre_at(person.stamp_ns)))
            if away_m <= earlier.radius_m + person.radius_m + self.params.speed_m_s * dt_s and away_m < best_m:
                best, best_m = earlier, away_m
        if best is None:
            return None
        velocity = (person.centre_xy_m - best.centre_xy_m) / ((person.stamp_ns - best.stamp_ns) / 1e9)
        speed = float(np.linalg.norm(velocity))
        return velocity * min(1.0, MAX_SPEED_M_S / speed) if speed > 0 else velocity

    def _find_phantoms(self, person: KeptPerson) -> None:
        """The pixels of frames fused lately that fall in a person found since (missed there: the
        first frame they showed in, most often), for the mapper to clear (take_phantoms). Their
        body reaches down to the floor under them, which those frames may show where this one
        does not (their legs out of its view): the lowest point about them in any of the frames."""
        recent = [(stamp_ns, geometry, mask) for stamp_ns, geometry, mask in self._fused
                  if abs(stamp_ns - person.stamp_ns) <= int(self.params.carry_s * 1e9)]  # fmt: skip
        floor_m = min([person.z_range_m[0], *(self._lowest_about(person, g, stamp_ns) for stamp_ns, g, _ in recent)])
        for stamp_ns, geometry, mask in recent:
            points, valid = geometry.points
            body = valid & self._inside(person, points, stamp_ns, tight=True, floor_m=floor_m)
            body = self._whole_body(body, person, geometry, stamp_ns, floor_m)
            masked = np.count_nonzero(body & mask) if mask is not None else 0
            if masked >= 0.5 * np.count_nonzero(body):  # masked there: what is left are its edges' neighbours
                continue
            missed = body & (True if mask is None else ~mask)
            if np.count_nonzero(missed) >= MIN_PERSON_PX:
                self._phantoms.append(dataclasses.replace(geometry, depth=np.where(missed, geometry.depth, 0)))
                self.counts.phantom_pixels += int(np.count_nonzero(missed))
            log.debug("person found at %.1f s: %d pixels of theirs at %.1f s, %d masked, %d phantom (from %.2f m up)",
                      person.stamp_ns / 1e9, np.count_nonzero(body), stamp_ns / 1e9, masked,
                      np.count_nonzero(missed), floor_m + PHANTOM_ABOVE_FLOOR_M)  # fmt: skip

    def _whole_body(self, body: np.ndarray, person: KeptPerson, geometry: FrameGeometry, stamp_ns: int,
                    floor_m: float) -> np.ndarray:  # fmt: skip
        """The body pixels, and the pixels joined to them by a continuous surface (no depth step of
        BODY_EDGE_M between neighbours) within the person's reach and height: the part of them the
        finding frame did not show (their head out of its view) but this one did."""
        if not body.any():
            return body
        points, valid = geometry.points
        depth_m = geometry.depth.astype(np.float32) / np.float32(geometry.depth_scale_per_m)
        z = points[..., 2]
        allowed = valid & self._within_reach(person, points, stamp_ns, PHANTOM_MARGIN_M)
        allowed &= (z >= floor_m + PHANTOM_ABOVE_FLOOR_M) & (z <= floor_m + PERSON_TALL_M)
        step = np.zeros(depth_m.shape, bool)  # a pixel beside a depth step: the edge between two surfaces
        across = np.abs(np.diff(depth_m, axis=1)) > BODY_EDGE_M
        down = np.abs(np.diff(depth_m, axis=0)) > BODY_EDGE_M
        step[:, 1:] |= across
        step[:, :-1] |= across
        step[1:] |= down
        step[:-1] |= down
        _, labels = cv2.connectedComponents((allowed & ~step).astype(np.uint8), connectivity=4)
        joined = np.isin(labels, np.unique(labels[body & (labels > 0)]))
        joined &= labels > 0
        edge = dilated(joined, 1) & allowed & step  # the body's own side of its edge, not the wall's beyond
        edge &= np.abs(depth_m - np.median(depth_m[joined])) <= BODY_DEPTH_M
        return body | joined | edge

    def _lowest_about(self, person: KeptPerson, geometry: FrameGeometry, stamp_ns: int) -> float:
        """The lowest point (1st percentile) a frame shows within the person's reach, below the
        part of them seen; inf where it shows none."""
        points, valid = geometry.points
        z = points[valid & self._within_reach(person, points, stamp_ns, PHANTOM_MARGIN_M)][:, 2]
        z = z[z < person.z_range_m[0]]
        return float(np.percentile(z, 1)) if len(z) >= MIN_PERSON_PX else np.inf

    def take_phantoms(self) -> list[FrameGeometry]:
        """The frames' depth at the pixels of people fused before they were found (0 elsewhere): a
        surface of theirs in the map, to unfuse (Mapper.clear_phantom)."""
        phantoms, self._phantoms = self._phantoms, []
        return phantoms

    def seen_at(self, stamp_ns: int) -> list[KeptPerson]:
        """The people seen in the frames up to stamp_ns, within carry_s of it: where they stand now."""
        return [p for p in self._kept_near(stamp_ns) if p.stamp_ns <= stamp_ns]

    def _kept_near(self, stamp_ns: int) -> list[KeptPerson]:
        carry_ns, predict_ns = int(self.params.carry_s * 1e9), int(self.params.predict_s * 1e9)
        return [
            p
            for p in self._kept
            if abs(p.stamp_ns - stamp_ns) <= (carry_ns if p.velocity_xy_m_s is None else predict_ns)
        ]

    def _people_about(self, held: _Held) -> bool:
        return (held.own_pixels is not None and held.own_pixels.any()) or bool(self._kept_near(held.stamp_ns))

    def _person_pixels(self, held: _Held) -> np.ndarray | None:
        carry_ns = int(max(self.params.carry_s, self.params.predict_s) * 1e9)
        while self._kept and self._kept[0].stamp_ns < held.stamp_ns - carry_ns:
            self._kept.popleft()
        kept = self._kept_near(held.stamp_ns)
        if held.own_pixels is None and not kept:
            return None
        points, valid = held.geometry.points
        mask = np.zeros(valid.shape, bool) if held.own_pixels is None else held.own_pixels.copy()
        for person in kept:
            mask |= valid & self._inside(person, points, held.stamp_ns)
        masked = int(np.count_nonzero(mask))
        if masked:
            self.counts.frames_masked += 1
            self.counts.pixels_masked += masked
        return mask

    def _own_pixels(self, d: Detection, geometry: FrameGeometry) -> np.ndarray:
        """A person's pixels in their own frame: the mask dilated, or the box gated by depth."""
        height, width = geometry.depth.shape
        if d.mask is not None:
            return dilated(full_mask(d.mask, d.box_xyxy_px, width, height))
        x0, y0, x1, y1 = d.box_xyxy_px
        cx0, cy0, cx1, cy1 = integer_box(
            (x0 + 0.25 * (x1 - x0), y0 + 0.25 * (y1 - y0), x1 - 0.25 * (x1 - x0), y1 - 0.25 * (y1 - y0)), width, height
        )
        bx0, by0, bx1, by1 = integer_box(d.box_xyxy_px, width, height)
        mask = np.zeros((height, width), bool)
        middle = geometry.depth[cy0:cy1, cx0:cx1]
        middle = middle[middle > 0]
        if middle.size == 0:
            return mask
        person_m = float(np.median(middle)) / geometry.depth_scale_per_m
        window_m = geometry.depth[by0:by1, bx0:bx1] / geometry.depth_scale_per_m
        mask[by0:by1, bx0:bx1] = (window_m > 0) & (np.abs(window_m - person_m) <= self.params.depth_gate_m)
        return mask

    def _inside(self, person: KeptPerson, points: np.ndarray, stamp_ns: int, *, tight: bool = False,
                floor_m: float | None = None) -> np.ndarray:  # fmt: skip
        """The points within the kept person's cylinder, widened by margin_m and for the time since
        they were seen, and as tall as a person wherever the part seen was (their legs may show in
        the next frame, their head in the one before); tight: widened by PHANTOM_MARGIN_M, from
        PHANTOM_ABOVE_FLOOR_M above the floor under them (floor_m; else the lowest point of theirs
        seen: their body, not the floor they stand on) to PHANTOM_ABOVE_HEAD_M above the highest
        seen."""
        reach = self._within_reach(person, points, stamp_ns, PHANTOM_MARGIN_M if tight else self.params.margin_m)
        low, high = person.z_range_m
        if tight:
            low, high = (low if floor_m is None else floor_m) + PHANTOM_ABOVE_FLOOR_M, high + PHANTOM_ABOVE_HEAD_M
        else:
            margin_m = self.params.margin_m
            low, high = min(low, high - PERSON_TALL_M) - margin_m, max(high, low + PERSON_TALL_M) + margin_m
        return reach & (points[..., 2] >= low) & (points[..., 2] <= high)

    def _within_reach(self, person: KeptPerson, points: np.ndarray, stamp_ns: int, margin_m: float) -> np.ndarray:
        """The points within the person's radius, widened by margin_m and by how far they may have
        walked since they were seen (along their walk, where it is known)."""
        known = person.velocity_xy_m_s is not None  # carried along their walk, the spread smaller
        spread_m_s = self.params.predicted_spread_m_s if known else self.params.speed_m_s
        widen_m = margin_m + spread_m_s * abs(stamp_ns - person.stamp_ns) / 1e9
        return np.linalg.norm(points[..., :2] - person.centre_at(stamp_ns), axis=-1) <= person.radius_m + widen_m


def _cylinder(points: np.ndarray, camera_xy_m: np.ndarray, stamp_ns: int) -> KeptPerson:
    """The upright cylinder a person's world points fill, seen from camera_xy_m: the camera sees
    the front of it, so its radius is half the points' width across the view (5th to 95th
    percentile) and its axis lies behind their median by the centroid of a half circle's arc
    (2 r / pi); their height span with the extremes trimmed (a mask's stray edge pixels)."""
    middle = np.median(points[:, :2], axis=0)
    away = middle - np.asarray(camera_xy_m, float)
    away = away / max(float(np.linalg.norm(away)), 1e-6)
    across = (points[:, :2] - middle) @ np.array([-away[1], away[0]])
    radius_m = float(np.clip(np.diff(np.percentile(across, [5, 95]))[0] / 2, MIN_RADIUS_M, MAX_RADIUS_M))
    low, high = np.percentile(points[:, 2], [2, 98])
    return KeptPerson(stamp_ns, middle + away * 2 * radius_m / np.pi, radius_m, (float(low), float(high)))
