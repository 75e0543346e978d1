"""The outputs a benchmark that runs services declares: their logs, its pictures, its JSON."""


def add_outputs(parser, name: str, out_what: str, json_help: str) -> None:
    """--log-dir (its services' logs), --out (out_what) and --json of `liftnav bench NAME`."""
    parser.add_argument("--log-dir", default=f"out/logs-bench-{name}")
    parser.add_argument("--out", default=f"out/bench-{name}", help=f"{out_what} ('' for none)")
    parser.add_argument("--json", action="store_true", help=json_help)
