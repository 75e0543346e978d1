"""liftnav bench NAME: benchmarks that print figures. Each benchmark module declares its own
arguments (`add_arguments(parser)`) and runs (`run(args)`); only the one asked for is imported, so
`liftnav bench --help` loads none of them."""

BENCHMARKS = {
    "mapper": "mapper throughput, memory and accuracy on a rendered world",
    "perception": "a recording's registry scored against a user's reference objects, with a picture",
    "lifting": "lifting precision, recall and centroid error on a rendered world",
    "phrases": "what people say to name objects, resolved as goal queries are",
    "detector": "detector backends (sim, centernet) and the mapper per frame, or a YOLO export's runtimes",
    "gateway": '"go to the tv" REST latency and the dashboard update delay',
    "load": "concurrent goal requests: none lost, 2xx or a clean 429 / 503, memory",
    "soak": "the stack for minutes: a reconnecting replay, steady goals, disk faults; leaks, losses, phantoms",
    "splat": "the Gaussian splat vs the TSDF's colour on held-out views; render time",
    "planner": "the paper's planner benchmark (Tables I and II, Figs. 3 and 4), every profile side by side",
    "scale": "floor-scale worlds (mapper and planner figures per world), a fleet, planner replicas",
    "mission": "a simulated robot sent to seen and out-of-view objects: arrivals, GT collisions, path lengths",
    "dynamic": "people walking through rendered worlds: ghost cells and holes in the map, people masked out and not",
    "drift": "drifting poses and loop closures: map accuracy, object errors, plan GT success, corrections on and off",
}


def benchmark(name: str):
    """The module of `liftnav bench NAME`."""
    match name:
        case "mapper":
            import benchmarks.mapper as module
        case "perception":
            import benchmarks.perception as module
        case "lifting":
            import benchmarks.lifting as module
        case "phrases":
            import benchmarks.phrases as module
        case "detector":
            import benchmarks.detector as module
        case "gateway":
            import benchmarks.gateway as module
        case "load":
            import benchmarks.load as module
        case "soak":
            import benchmarks.soak as module
        case "splat":
            import benchmarks.splat as module
        case "planner":
            import benchmarks.planner as module
        case "scale":
            import benchmarks.scale as module
        case "mission":
            import benchmarks.mission as module
        case "dynamic":
            import benchmarks.dynamic as module
        case "drift":
            import benchmarks.drift as module
        case _:
            raise ValueError(f"no benchmark {name!r}; there are {', '.join(BENCHMARKS)}")
    return module


def _run(args) -> None:
    benchmark(args.bench_command).run(args)


def add_to(commands, argv: list[str]) -> None:
    """The bench command; the benchmark argv names (`bench NAME ...`) gets its own arguments."""
    bench = commands.add_parser("bench", help="benchmarks that print figures").add_subparsers(
        dest="bench_command", required=True
    )
    asked = argv[1] if len(argv) > 1 and argv[0] == "bench" else None
    for name, help_text in BENCHMARKS.items():
        parser = bench.add_parser(name, help=help_text)
        if name == asked:
            benchmark(name).add_arguments(parser)
        parser.set_defaults(func=_run)
