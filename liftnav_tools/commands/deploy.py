"""liftnav deploy: Kubernetes manifests."""

from liftnav_tools.commands.arguments import write_or_print


def _deploy_k8s(args) -> None:
    from liftnav_tools.k8s import manifests_yaml

    write_or_print(
        manifests_yaml(args.robots.split(","), image_prefix=args.image_prefix, storage=args.storage), args.out
    )


def add_to(commands) -> None:
    deploy = commands.add_parser("deploy", help="deployment files").add_subparsers(dest="deploy_command", required=True)
    k8s = deploy.add_parser("k8s", help="Kubernetes manifests for zenohd and every service, from the service registry")
    k8s.add_argument("--robots", default="robot1", help="comma-separated: a mapper and a lifter (...) for each")
    k8s.add_argument("--image-prefix", default="liftnav/", help="images are PREFIX<service>:latest")
    k8s.add_argument("--storage", default="5Gi", help="each stateful service's volume claim")
    k8s.add_argument("--out", default=None, help="write here (default: stdout)")
    k8s.set_defaults(func=_deploy_k8s)
