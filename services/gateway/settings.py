"""Gateway settings, from GATEWAY_* environment variables."""

from pathlib import Path
from typing import Annotated

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from liftnav.bus_settings import ZenohSettings
from liftnav.tokens import TokenGrant, load_grants


class GatewaySettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="GATEWAY_", env_nested_delimiter="__")

    host: str = "127.0.0.1"
    port: Annotated[int, Field(ge=1, le=65535)] = 8000
    zenoh: ZenohSettings = ZenohSettings()
    plan_timeout_s: Annotated[float, Field(gt=0, le=60)] = Field(
        5.0, description="a route length's plan query (choosing among a class's instances)"
    )
    navigate_timeout_s: Annotated[float, Field(gt=0, le=120)] = Field(
        30.0, description="a new goal's query to the navigator: a braking robot and the first leg's plan"
    )
    registry_timeout_s: Annotated[float, Field(gt=0, le=30)] = 1.0
    view_timeout_s: Annotated[float, Field(gt=0, le=60)] = 20.0  # a splat view or .ply (a CPU render waits for a step)
    tokens: list[TokenGrant] = Field(default_factory=list, description="JSON list of {name, token, scope, robots}")
    tokens_file: Path | None = Field(None, description="a JSON file of the same list (a mounted secret)")
    auth_disabled: bool = Field(False, description="serve every request without a token: a trusted network only")
    cors_origins: list[str] = Field(default_factory=list, description="browser origins allowed to call the API")
    max_body_bytes: Annotated[int, Field(ge=1024)] = 65536
    phrase_model: bool = Field(True, description="phrases outside the synonym table matched by meaning")

    def grants(self) -> list[TokenGrant]:
        return [*self.tokens, *(load_grants(self.tokens_file) if self.tokens_file is not None else [])]
