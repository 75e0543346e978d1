"""Write a world as a dataset in the Replica (NICE-SLAM) layout, plus its ground truth.

DIR/results/frame000000.jpg     colour
DIR/results/depth000000.png     uint16 depth, metres = value / 6553.5 (Replica's scale)
DIR/results/instance000000.png  uint16 instance ids (our addition: the semantic camera)
DIR/traj.txt                    one world_from_camera 4x4 per line, row-major (OpenCV camera)
DIR/cam_params.json             {"camera": {"w", "h", "fx", "fy", "cx", "cy", "scale"}}
DIR/mesh.ply                    GT mesh, world frame, metres
DIR/objects.json                GT objects: id, label, aabb_min, aabb_max, centroid (metres)
DIR/instances.json              label of every instance id, structure included
DIR/triangle_instances.npy      the instance id of every triangle of mesh.ply
DIR/people.json                 a world with people: each one's id, radius and height, and where
                                each stood at every frame ([x, y] on the floor), frames FRAME_RATE_HZ apart
DIR/changes.json                a world with scripted changes (scripted_changes.py): each one's first
                                frame and time, the object, and its box before and after (none: removed)

so the folder is also a world folder (mesh_world.py): `--world DIR` renders it again (its mesh
and objects.json are the room as it was at the first frame).
"""

import json
from pathlib import Path

import cv2
import numpy as np
import open3d as o3d
from tqdm import tqdm

from liftnav_tools.sim.camera_path import station_path
from liftnav_tools.sim.render import Renderer, default_intrinsics
from liftnav_tools.sim.scripted_changes import world_at
from liftnav_tools.sim.world import World

REPLICA_DEPTH_SCALE_PER_M = 6553.5
FRAME_RATE_HZ = 10.0  # the recording's frames are this far apart in the world's time (where its people are)


def export_world(
    world: World,
    out_dir: Path,
    *,
    n_frames: int | None = None,
    width_px: int = 320,
    height_px: int = 240,
    show_progress: bool = True,
) -> Path:
    out_dir = Path(out_dir)
    results = out_dir / "results"
    results.mkdir(parents=True, exist_ok=True)
    intrinsics = default_intrinsics(width_px, height_px)
    poses = station_path(
        world.camera_stations, n_frames=n_frames or world.camera_frames, height_m=world.camera_height_m
    )
    now, renderer = world, Renderer(world)
    change_frames = {int(c.at_share * len(poses)) for c in world.changes}
    lines = []
    for i, world_from_camera in enumerate(
        tqdm(poses, desc=f"rendering {world.name}", unit="frame", disable=not show_progress)
    ):
        if i in change_frames:  # the room changes here: rendered as it is now
            now = world_at(world, i, len(poses))
            renderer = Renderer(now)
        frame = renderer.render(world_from_camera, intrinsics, time_s=i / FRAME_RATE_HZ)
        cv2.imwrite(
            str(results / f"frame{i:06d}.jpg"),
            cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR),
            [cv2.IMWRITE_JPEG_QUALITY, 92],
        )
        depth = np.clip(np.round(frame.depth_m * REPLICA_DEPTH_SCALE_PER_M), 0, 65535).astype(np.uint16)
        cv2.imwrite(str(results / f"depth{i:06d}.png"), depth)
        cv2.imwrite(str(results / f"instance{i:06d}.png"), frame.instance)
        lines.append(" ".join(f"{v:.9f}" for v in world_from_camera.reshape(-1)))
    (out_dir / "traj.txt").write_text("\n".join(lines) + "\n")
    camera = {
        "w": width_px,
        "h": height_px,
        "fx": intrinsics.fx_px,
        "fy": intrinsics.fy_px,
        "cx": intrinsics.cx_px,
        "cy": intrinsics.cy_px,
        "scale": REPLICA_DEPTH_SCALE_PER_M,
    }
    (out_dir / "cam_params.json").write_text(json.dumps({"camera": camera}, indent=2))
    o3d.io.write_triangle_mesh(str(out_dir / "mesh.ply"), world.legacy_mesh())
    np.save(out_dir / "triangle_instances.npy", world.mesh_arrays()[2])
    (out_dir / "objects.json").write_text(json.dumps(world.ground_truth(), indent=2))
    (out_dir / "instances.json").write_text(json.dumps({str(k): v for k, v in world.labels().items()}, indent=2))
    if world.people:
        (out_dir / "people.json").write_text(json.dumps(people_track(world, len(poses))))
    if world.changes:
        (out_dir / "changes.json").write_text(json.dumps(changes_record(world, len(poses)), indent=2))
    return out_dir


def changes_record(world: World, n_frames: int) -> list[dict]:
    """changes.json: each scripted change with its first frame, its time and the object's box
    before and after (after: None for an object taken away)."""
    record = []
    for change in world.changes:
        frame = int(change.at_share * n_frames)
        before, after = world_at(world, frame - 1, n_frames), world_at(world, frame, n_frames)
        named = change.edit.move_object or change.edit.remove_object
        (was,) = [o for o in before.objects if o.id == named.id]
        now = [o for o in after.objects if o.id == named.id]
        record.append({
            "kind": "moved" if change.edit.move_object else "removed",
            "frame": frame,
            "at_s": frame / FRAME_RATE_HZ,
            "object_id": was.id,
            "label": was.label,
            "aabb_before": [v.tolist() for v in was.aabb()],
            "aabb_after": [v.tolist() for v in now[0].aabb()] if now else None,
        })  # fmt: skip
    return record


def people_track(world: World, n_frames: int) -> dict:
    """people.json: the people of a world and where each stood at every frame."""
    return {
        "frame_rate_hz": FRAME_RATE_HZ,
        "people": [{"id": w.id, "radius_m": w.radius_m, "height_m": w.height_m} for w in world.people],
        "frames": [[w.position_at(i / FRAME_RATE_HZ).round(3).tolist() for w in world.people] for i in range(n_frames)],
    }
