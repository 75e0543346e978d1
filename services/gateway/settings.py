"""Gateway settings, from GATEWAY_* environment variables."""

from typing import Annotated

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from liftnav.bus import ZenohSettings


class GatewaySettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="GATEWAY_", env_nested_delimiter="__")

    host: str = "127.0.0.1"
    port: Annotated[int, Field(ge=1, le=65535)] = 8000
    zenoh: ZenohSettings = ZenohSettings()
    plan_timeout_s: Annotated[float, Field(gt=0, le=60)] = 5.0
    registry_timeout_s: Annotated[float, Field(gt=0, le=30)] = 1.0
