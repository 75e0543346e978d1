"""The picture of `liftnav bench mission`'s world: its mesh's slice at the robot's height, the
objects by label, and each mission's flown path (the body's own positions), numbered in order."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from benchmarks.mission_gt import ground_truth  # noqa: E402
from liftnav_tools.sim.world import World  # noqa: E402

SLICE_HEIGHT_M = 1.4


def draw_missions(path: Path, world: World, missions: list) -> Path:
    gt = ground_truth(world, cell_size_m=0.05)
    k = gt.cell_of([0.0, 0.0, SLICE_HEIGHT_M])[2]
    nx, ny = gt.distance_m.shape[:2]
    x0, y0 = gt.origin_world_m[:2]
    extent = (x0, x0 + nx * gt.cell_size_m, y0, y0 + ny * gt.cell_size_m)
    fig, ax = plt.subplots(figsize=(9, 7), dpi=110)
    ax.imshow((gt.distance_m[:, :, k] < 0.05).T, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=1.5)
    for obj in world.furniture():
        lo, hi = obj.aabb()
        ax.add_patch(Rectangle(lo[:2], *(hi - lo)[:2], fill=False, edgecolor="tab:orange", linewidth=1))
        ax.annotate(obj.label, (lo + hi)[:2] / 2, color="tab:orange", fontsize=7, ha="center")
    colours = plt.get_cmap("tab10")
    for index, mission in enumerate(missions):
        points = np.asarray(mission.path_world_m).reshape(-1, 3)
        if len(points) == 0:
            continue
        colour = colours(index % 10)
        style = "-" if mission.kind == "seen" else "--"
        name = f"{index + 1}. {mission.label} ({mission.kind}): {mission.status}, {mission.flown_m:.1f} m"
        ax.plot(points[:, 0], points[:, 1], style, color=colour, linewidth=1.8, label=name)
        ax.plot(*points[-1, :2], "*", color=colour, markersize=12)
        ax.annotate(str(index + 1), points[-1, :2], textcoords="offset points", xytext=(5, 5), color=colour)
    ax.set_xlabel("x (m, world)")
    ax.set_ylabel("y (m, world)")
    ax.set_title(f"{world.name}: missions flown (solid: seen, dashed: explored for), mesh at z = {SLICE_HEIGHT_M} m")
    ax.set_aspect("equal")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path
