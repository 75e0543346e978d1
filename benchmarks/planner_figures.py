"""Pictures of a world's benchmark trajectories, like the paper's Figs. 3 and 4: a top-down and
a side view of the GT furniture with every profile's trajectories, collisions (samples closer
than r to the GT surface) marked with red crosses."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

from benchmarks.planner_queries import Outcome  # noqa: E402
from liftnav.polyline import resample  # noqa: E402
from liftnav_tools.evaluation import SurfaceDistance  # noqa: E402
from liftnav_tools.sim.world import World  # noqa: E402

PROFILE_COLOURS = {"paper": "tab:orange", "fast": "tab:blue", "fast-sums": "tab:green", "astar-seed": "tab:gray"}
MODE_STYLES = {"position": "-", "approach": "-", "centroid": "--"}


def _furniture(ax, world: World, axes: tuple[int, int]) -> None:
    polygons, colours = [], []
    side_view = axes == (0, 2)
    for obj in world.objects:
        if obj.label in ("floor", "ceiling") or (side_view and obj.is_structure and not _is_partition(obj, world)):
            continue  # the outer walls would hide the room in a side view
        for part in obj.parts:
            polygons += list(part.vertices[part.triangles][:, :, axes])
            colours += [np.asarray(obj.color_rgb) / 255.0] * len(part.triangles)
    ax.add_collection(PolyCollection(polygons, facecolors=colours, edgecolors="none", alpha=0.35))


def _is_partition(obj, world: World) -> bool:
    lo, hi = obj.aabb()
    world_lo, world_hi = world.bounds_m()
    return bool(np.all(lo[:2] > world_lo[:2] + 0.05) and np.all(hi[:2] < world_hi[:2] - 0.05))


def draw_world_trajectories(
    out_dir: Path, world: World, surface: SurfaceDistance, outcomes: list[Outcome], *, scenario: str, robot_radius_m
) -> list[Path]:
    """Writes DIR/<world>-<scenario>-top.png and -side.png."""
    out_dir.mkdir(parents=True, exist_ok=True)
    label = world.name.replace(":", "-")
    written = []
    for view, axes in (("top", (0, 1)), ("side", (0, 2))):
        world_lo, world_hi = (bound[list(axes)] for bound in world.bounds_m())
        size = world_hi - world_lo
        fig, ax = plt.subplots(figsize=(2.0 + 1.0 * size[0], 1.0 + 1.0 * size[1]), dpi=100)
        _furniture(ax, world, axes)
        shown = set()
        for outcome in outcomes:
            if outcome.path is None:
                ax.plot(*outcome.query.start_world_m[list(axes)], "x", color="black", markersize=6)
                continue
            points = outcome.path.points_world_m
            colour = PROFILE_COLOURS.get(outcome.profile, "tab:purple")
            key = (outcome.profile, outcome.query.goal_mode)
            ax.plot(
                points[:, axes[0]],
                points[:, axes[1]],
                MODE_STYLES.get(outcome.query.goal_mode, "-"),
                color=colour,
                linewidth=1.4,
                label=f"{outcome.profile} ({outcome.query.goal_mode})" if key not in shown else None,
            )
            shown.add(key)
            ax.plot(*points[0, list(axes)], "o", color="tab:green", markersize=4)
            ax.plot(*points[-1, list(axes)], "*", color=colour, markersize=8)
            dense = resample(points, 0.01)
            hits = dense[surface(dense) < robot_radius_m]
            if len(hits):
                ax.plot(hits[:, axes[0]], hits[:, axes[1]], "x", color="red", markersize=4, zorder=5)
        ax.set_xlim(world_lo[0] - 0.1, world_hi[0] + 0.1)
        ax.set_ylim(world_lo[1] - 0.1, world_hi[1] + 0.1)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m, world)")
        ax.set_ylabel("y (m, world)" if view == "top" else "z (m, world)")
        ax.set_title(f"{world.name}, Scenario {scenario}, {view} view (red x: closer than r to the GT surface)")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        path = out_dir / f"{label}-{scenario}-{view}.png"
        fig.savefig(path, bbox_inches="tight")
        plt.close(fig)
        written.append(path)
    return written
