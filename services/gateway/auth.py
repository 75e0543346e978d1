"""Bearer tokens and their scopes.

A grant is a named token with a scope — `read` (every GET) or `write` (GET and every request that
changes state: goals, cancel, snapshots) — and the robots it may touch (`*`: all). The token
comes in `Authorization: Bearer <token>`; GET requests may carry it as `?token=` instead, since a
browser's EventSource and <img> cannot set headers (the dashboard's read-only link).

Tokens are kept only as SHA-256 digests; a presented token is hashed and compared with every
grant's digest by `hmac.compare_digest`, so neither the comparison nor the number of grants
tried tells how close a guess came. Neither a token nor its digest is ever logged.
"""

import hashlib
import hmac
import logging
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, HTTPException, Request

from liftnav.tokens import TokenGrant

log = logging.getLogger(__name__)

READ_METHODS = ("GET", "HEAD", "OPTIONS")


def _digest(token: str) -> bytes:
    return hashlib.sha256(token.encode()).digest()


@dataclass(frozen=True)
class Principal:
    """Who a request comes from."""

    name: str
    scope: str
    robots: frozenset[str]

    def may_touch(self, robot_id: str) -> bool:
        return "*" in self.robots or robot_id in self.robots


ANONYMOUS = Principal(name="anonymous", scope="write", robots=frozenset({"*"}))


class Authorizer:
    """enabled=False lets every request through (GATEWAY_AUTH_DISABLED, a trusted network only)."""

    def __init__(self, grants: list[TokenGrant], *, enabled: bool = True) -> None:
        if enabled and not grants:
            raise ValueError(
                "the gateway has no tokens: set GATEWAY_TOKENS (a JSON list of grants) or GATEWAY_TOKENS_FILE, "
                "or GATEWAY_AUTH_DISABLED=true on a trusted network"
            )
        self.enabled = enabled
        self._grants = [
            (_digest(g.token.get_secret_value()), Principal(g.name, g.scope, frozenset(g.robots))) for g in grants
        ]

    def principal(self, token: str) -> Principal | None:
        presented = _digest(token)
        found = None
        for digest, principal in self._grants:  # every grant is compared: no early exit
            if hmac.compare_digest(presented, digest):
                found = principal
        return found

    def authorize(self, request: Request) -> Principal:
        """The request's principal; 401 without a valid token, 403 outside its scope."""
        if not self.enabled:
            return ANONYMOUS
        reading = request.method in READ_METHODS
        token = _bearer(request) or (request.query_params.get("token") if reading else None)
        if not token:
            raise HTTPException(
                401,
                "this endpoint needs a token: send 'Authorization: Bearer <token>'"
                + (" or ?token=<token>" if reading else ""),
                headers={"WWW-Authenticate": "Bearer"},
            )
        principal = self.principal(token)
        if principal is None:
            raise HTTPException(
                401,
                "the token is not valid for this gateway",
                headers={"WWW-Authenticate": 'Bearer error="invalid_token"'},
            )
        if not reading and principal.scope != "write":
            raise HTTPException(403, f"token {principal.name!r} is read-only; changing state needs a write token")
        robot_id = request.path_params.get("robot_id")
        if robot_id is not None and not principal.may_touch(robot_id):
            raise HTTPException(403, f"token {principal.name!r} may not touch robot {robot_id!r}")
        return principal


def _bearer(request: Request) -> str | None:
    scheme, _, credentials = request.headers.get("authorization", "").partition(" ")
    return credentials.strip() if scheme.lower() == "bearer" and credentials.strip() else None


def authorize(request: Request) -> Principal:
    return request.app.state.authorizer.authorize(request)


PrincipalDep = Annotated[Principal, Depends(authorize)]
