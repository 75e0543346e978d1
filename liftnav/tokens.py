"""Gateway tokens as files and settings hold them: a named token, its scope and its robots.

`liftnav token new` writes them, the gateway's settings read them (GATEWAY_TOKENS,
GATEWAY_TOKENS_FILE); what a request may do with one is the gateway's (services/gateway/auth.py).
"""

from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, Field, SecretStr, TypeAdapter


class TokenGrant(BaseModel):
    """One entry of GATEWAY_TOKENS / GATEWAY_TOKENS_FILE."""

    name: Annotated[str, Field(min_length=1, max_length=64, description="who holds it; shown in logs, never the token")]
    token: Annotated[
        SecretStr, Field(min_length=16, description="at least 16 characters, e.g. secrets.token_urlsafe()")
    ]
    scope: Literal["read", "write"] = "read"
    robots: list[str] = Field(default_factory=lambda: ["*"], description="robot ids it may touch; '*' for all")


def load_grants(path: Path) -> list[TokenGrant]:
    """A JSON list of grants; a ValueError that names the file when it is not one."""
    try:
        return TypeAdapter(list[TokenGrant]).validate_json(Path(path).read_bytes())
    except (OSError, ValueError) as exc:
        raise ValueError(f"the token file {path} is not a readable JSON list of grants: {exc}") from None
