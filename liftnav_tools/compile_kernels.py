"""`python -m liftnav_tools.compile_kernels`: compiles the services' numba kernels into numba's
on-disk cache (`__pycache__` beside each module), once, at install (scripts/bootstrap.sh). Without
it the first process to need a kernel compiles it (the planner's take about 30 s of CPU, the
mapper's about 5 s and the splatter's about 8 s), and each of several processes started at once
compiles its own copy."""

import time

from liftnav.compiled import numba


def main() -> None:
    from services.mapper import occupancy, raycast
    from services.planner import planning
    from services.splatter import numba_rasterizer

    for name, warm_up in (
        ("planner (every profile)", planning.warm_up),
        ("mapper (planning grid)", occupancy.warm_up),
        ("mapper (fused depth)", raycast.warm_up),
        ("splatter (rasterizer)", numba_rasterizer.warm_up),
    ):
        started = time.monotonic()
        warm_up()
        print(f"compile_kernels: {name}: {time.monotonic() - started:.1f} s (numba {numba.__version__})", flush=True)


if __name__ == "__main__":
    main()
