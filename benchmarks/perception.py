"""`liftnav bench perception --dataset DIR --reference FILE`: a recording through the perception
pipeline as the services run it (mapper, detector backend, lifter with the evidence rules its
model asks for; benchmarks/pipeline.py), its registry scored against the user's reference objects
(benchmarks/reference_scoring.py; LiftNav's frame is the recording's turned so that z is up, and
the reference is turned with it), and a top-down picture of the lifted objects and the reference
over the map."""

import json
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from benchmarks.pipeline import perceive  # noqa: E402
from benchmarks.reference_scoring import read_reference, score  # noqa: E402
from liftnav.depth_range import DEPTH_MAX_M  # noqa: E402
from liftnav.messages import MapSlices  # noqa: E402
from liftnav_tools.datasets import open_dataset  # noqa: E402
from liftnav_tools.datasets.extent import depth_extent_m  # noqa: E402
from services.detector.backends import load_backend  # noqa: E402
from services.detector.settings import DetectorSettings  # noqa: E402
from services.lifter.evidence import rules_in_force  # noqa: E402


def add_arguments(parser) -> None:
    """`liftnav bench perception`'s arguments."""
    parser.add_argument("--dataset", required=True, help="a recording LiftNav reads (any layout of liftnav play)")
    parser.add_argument(
        "--reference", required=True, help="JSON reference objects (label, centroid_m in the recording's frame)"
    )
    parser.add_argument("--detector", default="auto", choices=["auto", "sim", "centernet"])
    parser.add_argument("--out", default="out/bench-perception", help="folder for perception.png and .json")
    parser.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")


def run(args) -> dict:
    dataset = open_dataset(args.dataset)
    lifted_from_recording = np.asarray(getattr(dataset, "zup_from_world", np.eye(4)), float)
    references = read_reference(Path(args.reference), lifted_from_recording)
    detector = load_backend(DetectorSettings(backend=args.detector))
    started = time.perf_counter()
    perception = perceive(
        Path(args.dataset),
        bounds_m=depth_extent_m(dataset, DEPTH_MAX_M),
        lift=True,
        label=f"perceiving {Path(args.dataset).name}",
        detector=detector,
        dataset=dataset,
    )
    seconds = time.perf_counter() - started
    instances = perception.registry.instances()
    result = score(instances, references)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    picture = draw(out / "perception.png", perception, instances, references, title=Path(args.dataset).name)
    result.update(
        dataset=str(args.dataset),
        frames=len(dataset),
        detector=detector.name,
        detections=perception.detections_by_backend,
        evidence=rules_in_force(perception.registry.params).model_dump(),
        seconds=round(seconds, 1),
        picture=str(picture),
        objects=[
            {"id": i.id, "label": i.label, "centroid_m": np.round(i.centroid_world_m, 3).tolist(),
             "observations": i.observations, "views": i.views, "support": round(i.support, 2)}
            for i in instances
        ],
    )  # fmt: skip
    (out / "perception.json").write_text(json.dumps(result, indent=1))
    _print(result)
    if args.json:
        print(json.dumps(result))
    return result


def _print(result: dict) -> None:
    print(
        f"perception benchmark: {result['dataset']}, {result['frames']} frames in {result['seconds']} s, detector "
        f"{result['detector']} ({', '.join(f'{n}: {c} detections' for n, c in result['detections'].items())}), "
        f"registry evidence {result['evidence']}"
    )
    for label, c in result["classes"].items():
        precision = "-" if c["precision"] is None else f"{c['precision']:.2f}"
        errors = ", ".join(f"{e:.2f}" for e in c["centroid_errors_m"]) or "-"
        print(
            f"  {label:14s} {c['instances']:2d} lifted, {c['references']:2d} in the reference: precision {precision}, "
            f"recall {c['recall']:.2f}, centroid errors {errors} m"
        )
    totals = result["totals"]
    print(
        f"  all referenced classes: precision {totals['precision']}, recall {totals['recall']}, median centroid "
        f"error {totals['median_centroid_error_m']} m"
    )
    if result["unreferenced"]:
        listed = ", ".join(f"{label} x{n}" for label, n in sorted(result["unreferenced"].items()))
        print(f"  lifted, classes the reference does not list (not scored): {listed}")
    print(f"  picture: {result['picture']}")


def draw(path: Path, perception, instances, references, *, title: str) -> Path:
    """Top-down: occupied map cells (darker: more of the column occupied), the lifted objects'
    boxes and labels (orange), the reference objects (blue crosses, their match radius dashed)."""
    grid = perception.mapper.grid
    occupied = (grid.states == MapSlices.OCCUPIED).sum(axis=2)
    x0, y0 = grid.origin_m[:2]
    nx, ny = occupied.shape
    extent = (x0, x0 + nx * grid.cell_size_m, y0, y0 + ny * grid.cell_size_m)
    fig, ax = plt.subplots(figsize=(9, 8), dpi=110)
    ax.imshow(np.log1p(occupied).T, origin="lower", extent=extent, cmap="Greys", interpolation="nearest")
    for r in references:
        ax.plot(*r.centroid_m[:2], "x", color="tab:blue", markersize=9, markeredgewidth=2)
        ax.add_patch(plt.Circle(r.centroid_m[:2], r.match_radius_m, fill=False, linestyle="--", color="tab:blue"))
        ax.annotate(
            r.label, r.centroid_m[:2], textcoords="offset points", xytext=(4, -12), color="tab:blue", fontsize=8
        )
    for i in instances:
        lo, hi = np.asarray(i.aabb_min_world_m), np.asarray(i.aabb_max_world_m)
        ax.add_patch(Rectangle(lo[:2], *(hi - lo)[:2], fill=False, edgecolor="tab:orange", linewidth=1.5))
        ax.plot(*i.centroid_world_m[:2], "+", color="tab:orange", markersize=9)
        ax.annotate(f"{i.label} #{i.id}", i.centroid_world_m[:2], textcoords="offset points", xytext=(4, 4),
                    color="tab:orange", fontsize=8, weight="bold")  # fmt: skip
    ax.set_title(f"{title}: lifted objects (orange) and the reference (blue), top down")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
