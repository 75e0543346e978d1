"""liftnav bus: the deployment's router config."""

from liftnav_tools.commands.arguments import write_or_print


def _router_config(args) -> None:
    import json

    from liftnav.bus_acl import router_config

    write_or_print(json.dumps(router_config(listen=args.listen, certs_dir=args.certs_dir), indent=2) + "\n", args.out)


def add_to(commands) -> None:
    bus = commands.add_parser("bus", help="the deployment's bus").add_subparsers(dest="bus_command", required=True)
    router = bus.add_parser("router-config", help="zenohd's config: mutual TLS and the access-control list")
    router.add_argument("--listen", default="tls/0.0.0.0:7447")
    router.add_argument("--certs-dir", default="/etc/zenoh/certs", help="where the router finds its certificates")
    router.add_argument("--out", default="", help="file to write (default: print it)")
    router.set_defaults(func=_router_config)
