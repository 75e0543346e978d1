"""`NAME+changes`: a world whose room changes during the run, as a home does: a piece of furniture
(a chair where there is one) is moved MOVE_M along the floor, and another object (the tv where
there is one) is taken away. Each is one the camera path shows (its centre in view, unhidden) for
at least SEEN_BEFORE frames and again for SEEN_AFTER frames later; it changes halfway between, out
of view. The move's direction is the one of 8 whose new place the camera sees most after, clear of
every other object and inside the room.

The changes are world edits (world_edits.py) with their time as a share of the run: a recording
renders each frame from the world as it is then and lists them in changes.json (export.py); the
simulated robot makes them on its clock, the share taken of the world's own frame count.
"""

import dataclasses
from dataclasses import dataclass

import numpy as np
import open3d as o3d
import open3d.core as o3c

from liftnav.geometry import invert_rigid, transform_points
from liftnav_tools.sim.world import World, WorldObject
from liftnav_tools.sim.world_edits import MoveObject, RemoveObject, WorldEdit, apply_edit

CHANGES_SUFFIX = "+changes"
MOVE_M = 1.0
SEEN_BEFORE, SEEN_AFTER = 4, 5  # frames in view before a change (to be lifted) and in one stretch after
MOVED_FIRST = ("chair", "stool", "bench", "plant", "potted plant", "box")
REMOVED_FIRST = ("tv", "laptop", "vase", "lamp", "plant", "potted plant")
CLEARANCE_M = 0.1  # between the moved object's new box and any other's
MAX_RANGE_M = 6.0  # a centre farther from the camera is not counted as in view


@dataclass(frozen=True)
class ScriptedChange:
    at_share: float  # of the run's frames
    edit: WorldEdit

    def at_s(self, n_frames: int, frame_rate_hz: float) -> float:
        return self.at_share * n_frames / frame_rate_hz

    def describe(self) -> str:
        what = self.edit.move_object or self.edit.remove_object
        if self.edit.move_object is not None:
            return f"object {what.id} moved by {np.round(what.by_m, 2).tolist()} m at {self.at_share:.0%} of the run"
        return f"object {what.id} removed at {self.at_share:.0%} of the run"


def in_view(points_world_m: np.ndarray, poses: list[np.ndarray], intrinsics, scene=None, reach_m=None) -> np.ndarray:
    """(frames, points) bool: each point in front of the camera, within MAX_RANGE_M, projecting
    inside the image away from its border (a tenth of each side); with a raycasting scene, also
    not hidden: the ray to it meets no surface before the last reach_m (per point) of the way."""
    matrix = intrinsics.matrix()
    width, height = intrinsics.width_px, intrinsics.height_px
    shown = np.zeros((len(poses), len(points_world_m)), bool)
    for i, world_from_camera in enumerate(poses):
        camera = transform_points(invert_rigid(world_from_camera), points_world_m)
        z = camera[:, 2]
        safe = np.where(z > 0.2, z, 1.0)
        u = matrix[0, 0] * camera[:, 0] / safe + matrix[0, 2]
        v = matrix[1, 1] * camera[:, 1] / safe + matrix[1, 2]
        inside = (u > 0.1 * width) & (u < 0.9 * width) & (v > 0.1 * height) & (v < 0.9 * height)
        shown[i] = (z > 0.2) & (z < MAX_RANGE_M) & inside
        if scene is not None and shown[i].any():
            origin = np.asarray(world_from_camera)[:3, 3]
            along = points_world_m - origin
            distance = np.linalg.norm(along, axis=1)
            rays = np.hstack([np.broadcast_to(origin, along.shape), along / distance[:, None]]).astype(np.float32)
            hit_m = scene.cast_rays(o3c.Tensor(rays))["t_hit"].numpy()
            shown[i] &= hit_m >= distance - reach_m
    return shown


def _scene(world: World):
    vertices, triangles, _ = world.mesh_arrays()
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3c.Tensor(vertices.astype(np.float32)), o3c.Tensor(triangles.astype(np.uint32)))
    return scene


def _boxes_overlap(lo_a, hi_a, lo_b, hi_b, margin_m: float) -> bool:
    """Whether two boxes come within margin_m of each other across the floor and overlap in height."""
    margin = np.array([margin_m, margin_m, 0.0])
    return bool(np.all(lo_a - margin < hi_b) and np.all(lo_b - margin < hi_a))


def plan_changes(world: World, poses: list[np.ndarray], intrinsics) -> list[ScriptedChange]:
    """The world's move and removal (see the module's text); ValueError when it has no furniture
    to change."""
    furniture = world.furniture()
    if len(furniture) < 2:
        raise ValueError(f"{world.name} has {len(furniture)} pieces of furniture: {CHANGES_SUFFIX} needs two to change")
    scene = _scene(world)
    centres = np.array([np.mean(o.aabb(), axis=0) for o in furniture])
    half_diagonals = np.array([np.linalg.norm(np.subtract(*o.aabb())) / 2 for o in furniture])
    shown = in_view(centres, poses, intrinsics, scene, half_diagonals)
    when = {o.id: _change_frame(shown[:, i]) for i, o in enumerate(furniture)}
    changeable = [o for o in furniture if when[o.id] is not None]
    if len(changeable) < 2:
        raise ValueError(f"{world.name}: its camera path shows {len(changeable)} objects again after a while; "
                         f"{CHANGES_SUFFIX} needs two")  # fmt: skip

    def first(labels, others) -> WorldObject:
        rank = {label: i for i, label in enumerate(labels)}
        return min(others, key=lambda o: (rank.get(o.label, len(rank)), o.id))

    moved = first(MOVED_FIRST, changeable)
    by_m = _move(world, moved, poses[when[moved.id] :], intrinsics, scene)
    removed = first(REMOVED_FIRST, [o for o in changeable if o.id != moved.id])
    n = len(poses)
    return [
        ScriptedChange(when[moved.id] / n, WorldEdit(move_object=MoveObject(id=moved.id, by_m=tuple(by_m)))),
        ScriptedChange(when[removed.id] / n, WorldEdit(remove_object=RemoveObject(id=removed.id))),
    ]


def _change_frame(shown: np.ndarray) -> int | None:
    """Halfway between the first stretch of SEEN_BEFORE frames in view (or more) and the next
    stretch of SEEN_AFTER; None where there is none."""
    frames = np.flatnonzero(shown)
    if len(frames) == 0:
        return None
    stretches = np.split(frames, np.flatnonzero(np.diff(frames) > 1) + 1)
    for i, before in enumerate(stretches):
        if len(before) < SEEN_BEFORE:
            continue
        after = next((s for s in stretches[i + 1 :] if len(s) >= SEEN_AFTER), None)
        return None if after is None else int((before[-1] + after[0] + 1) // 2)
    return None


def _move(world: World, moved, poses_after: list[np.ndarray], intrinsics, scene) -> np.ndarray:
    """The floor direction (of 8) that puts the object MOVE_M away where the camera sees it most,
    clear of everything else and inside the room."""
    lo, hi = moved.aabb()
    room_lo, room_hi = world.bounds_m()
    others = [o.aabb() for o in world.objects if o.id != moved.id]
    best, best_seen = None, -1
    for angle in np.arange(8) * np.pi / 4:
        by_m = MOVE_M * np.array([np.cos(angle), np.sin(angle), 0.0])
        new_lo, new_hi = lo + by_m, hi + by_m
        if np.any(new_lo[:2] < room_lo[:2] + CLEARANCE_M) or np.any(new_hi[:2] > room_hi[:2] - CLEARANCE_M):
            continue
        footprint_lo, footprint_hi = new_lo + [0, 0, 0.05], new_hi  # resting on the floor is no overlap
        if any(_boxes_overlap(footprint_lo, footprint_hi, o_lo, o_hi, CLEARANCE_M) for o_lo, o_hi in others):
            continue
        reach_m = np.array([np.linalg.norm(hi - lo) / 2])
        seen = int(in_view(((new_lo + new_hi) / 2)[None], poses_after, intrinsics, scene, reach_m).sum())
        if seen > best_seen:
            best, best_seen = by_m, seen
    if best is None:
        where = f"{MOVE_M:.0f} m from the {moved.label} (object {moved.id})"
        raise ValueError(f"{world.name}: no clear floor {where} to move it to")
    return best.round(3) + 0.0  # (no -0.0)


def with_changes(world: World) -> World:
    """The world with its scripted changes (plan_changes on its own camera path)."""
    from liftnav_tools.sim.camera_path import station_path
    from liftnav_tools.sim.render import default_intrinsics

    poses = station_path(world.camera_stations, n_frames=world.camera_frames, height_m=world.camera_height_m)
    changes = plan_changes(world, poses, default_intrinsics())
    return dataclasses.replace(world, name=f"{world.name}{CHANGES_SUFFIX}", changes=changes)


def world_at(world: World, frame: int, n_frames: int) -> World:
    """The world as its scripted changes have left it by frame `frame` of `n_frames`."""
    for change in world.changes:
        if frame >= int(change.at_share * n_frames):
            world = apply_edit(world, change.edit)[0]
    return world
