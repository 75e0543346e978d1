"""The echo service: its settings and its run loop, as a LiftNav service has them."""

import logging

import zenoh
from pydantic_settings import BaseSettings, SettingsConfigDict

from liftnav.bus import declare_presence, declare_status
from liftnav.bus_settings import ZenohSettings
from tests.extra_service import echo_key

log = logging.getLogger(__name__)


class EchoSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="ECHO_", env_nested_delimiter="__")

    robot_id: str = "robot1"
    zenoh: ZenohSettings = ZenohSettings()


class EchoService:
    def __init__(self, settings: EchoSettings, session: zenoh.Session) -> None:
        self.settings, self.session = settings, session
        self.answered = 0

    def _on_query(self, query: zenoh.Query) -> None:
        payload = query.payload.to_bytes() if query.payload is not None else b""
        query.reply(echo_key(self.settings.robot_id), payload)
        query.drop()
        self.answered += 1

    def run(self, stop) -> None:
        declared = [
            self.session.declare_queryable(echo_key(self.settings.robot_id), self._on_query),
            declare_status(
                self.session, "echo", lambda: {"robot_id": self.settings.robot_id, "answered": self.answered}
            ),
            declare_presence(self.session, "echo"),
        ]
        log.info("echo for %s ready", self.settings.robot_id)
        try:
            stop.wait()
        finally:
            for entity in declared:
                entity.undeclare()
