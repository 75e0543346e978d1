"""liftnav token: gateway tokens."""

from pathlib import Path


def _token_new(args) -> None:
    import json
    import os
    import secrets

    from liftnav.tokens import TokenGrant, load_grants

    path = Path(args.file)
    grants = load_grants(path) if path.exists() else []
    if any(g.name == args.name for g in grants):
        raise ValueError(f"{path} already has a token named {args.name!r}")
    token = secrets.token_urlsafe(32)
    grant = TokenGrant(name=args.name, token=token, scope=args.scope, robots=args.robots.split(","))
    rows = [g.model_dump(mode="json") | {"token": g.token.get_secret_value()} for g in (*grants, grant)]
    path.parent.mkdir(parents=True, exist_ok=True)
    descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(descriptor, "w") as file:
        json.dump(rows, file, indent=2)
        file.write("\n")
    print(f"added {args.scope} token {args.name!r} for robots {args.robots} to {path}:\n{token}")


def add_to(commands) -> None:
    token = commands.add_parser("token", help="gateway tokens").add_subparsers(dest="token_command", required=True)
    new = token.add_parser("new", help="add a new random token to a gateway tokens file (GATEWAY_TOKENS_FILE)")
    new.add_argument("--name", required=True, help="who holds it")
    new.add_argument("--scope", choices=["read", "write"], default="read")
    new.add_argument("--robots", default="*", help="comma-separated robot ids it may touch, '*' for all")
    new.add_argument("--file", default="deploy/gateway-tokens.json")
    new.set_defaults(func=_token_new)
