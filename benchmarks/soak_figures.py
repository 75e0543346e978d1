"""The soak's samples as a CSV and a picture: each service's RSS and open files against time,
the faults marked."""

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def write_samples(path: Path, samples: dict[str, list]) -> Path:
    with open(path, "w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(["service", "t_s", "pid", "rss_mb", "open_files"])
        for name, rows in sorted(samples.items()):
            writer.writerows([name, round(s.t_s, 1), s.pid, round(s.rss_mb, 2), s.open_files] for s in rows)
    return path


def draw_memory(path: Path, samples: dict[str, list], faults: list, title: str) -> Path:
    figure, (rss_axes, files_axes) = plt.subplots(2, 1, figsize=(11, 8), sharex=True)
    for index, (name, rows) in enumerate(sorted(samples.items())):
        colour = f"C{index}"
        for n, pid in enumerate(dict.fromkeys(s.pid for s in rows)):  # a restarted process: a new line
            mine = [s for s in rows if s.pid == pid]
            t_min = [s.t_s / 60 for s in mine]
            rss_axes.plot(t_min, [s.rss_mb for s in mine], color=colour, label=None if n else name, linewidth=1.2)
            files_axes.plot(t_min, [s.open_files for s in mine], color=colour, linewidth=1.2)
    for fault in faults:
        if fault.injected_s is None or fault.skipped:
            continue
        for axes in (rss_axes, files_axes):
            axes.axvspan(
                fault.injected_s / 60, (fault.cleared_s or fault.injected_s) / 60 + 0.02, color="red", alpha=0.15
            )
        rss_axes.annotate(
            fault.name, (fault.injected_s / 60, rss_axes.get_ylim()[1]), fontsize=7, rotation=90, va="top"
        )
    rss_axes.set_ylabel("RSS (MB)")
    files_axes.set_ylabel("open files")
    files_axes.set_xlabel("minutes (a process restarted by a fault starts a new line)")
    rss_axes.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.0, 0.5))
    rss_axes.set_title(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
