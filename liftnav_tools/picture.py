"""Top-down pictures of a map slice with objects and trajectories (matplotlib, no display)."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from liftnav.map_grid import RobotMap  # noqa: E402
from liftnav.messages import ObjectInstance  # noqa: E402

# MapSlices.UNKNOWN / FREE / OCCUPIED
STATE_COLOURS = ListedColormap(["#b8b8b8", "#ffffff", "#202020"])


def draw_top_down(
    path: Path,
    robot_map: RobotMap,
    *,
    height_m: float,
    objects: list[ObjectInstance],
    trajectory_world_m: np.ndarray | None = None,
    title: str = "",
) -> Path:
    """Writes a PNG: the map's z-slice at height_m, object boxes with labels, the trajectory."""
    k = int(np.clip((height_m - robot_map.origin_world_m[2]) / robot_map.cell_size_m, 0, robot_map.states.shape[2] - 1))
    x0, y0 = robot_map.origin_world_m[:2]
    nx, ny = robot_map.states.shape[:2]
    extent = (x0, x0 + nx * robot_map.cell_size_m, y0, y0 + ny * robot_map.cell_size_m)
    fig, ax = plt.subplots(figsize=(8, 7), dpi=110)
    ax.imshow(
        robot_map.states[:, :, k].T,
        origin="lower",
        extent=extent,
        cmap=STATE_COLOURS,
        vmin=0,
        vmax=2,
        interpolation="nearest",
    )
    for obj in objects:
        lo, hi = np.asarray(obj.aabb_min_world_m), np.asarray(obj.aabb_max_world_m)
        ax.add_patch(Rectangle(lo[:2], *(hi - lo)[:2], fill=False, edgecolor="tab:orange", linewidth=1.5))
        ax.plot(*obj.centroid_world_m[:2], "+", color="tab:orange")
        ax.annotate(
            f"{obj.label} #{obj.id}",
            obj.centroid_world_m[:2],
            textcoords="offset points",
            xytext=(4, 4),
            color="tab:orange",
            fontsize=9,
            weight="bold",
        )
    if trajectory_world_m is not None and len(trajectory_world_m):
        ax.plot(
            trajectory_world_m[:, 0], trajectory_world_m[:, 1], "-", color="tab:blue", linewidth=2, label="trajectory"
        )
        ax.plot(*trajectory_world_m[0, :2], "o", color="tab:green", label="start")
        ax.plot(*trajectory_world_m[-1, :2], "*", color="tab:red", markersize=12, label="goal")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_xlabel("x (m, world)")
    ax.set_ylabel("y (m, world)")
    ax.set_title(title or f"map slice at z = {height_m:.2f} m (grey unknown, black occupied)")
    ax.set_aspect("equal")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path
