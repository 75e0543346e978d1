"""The embedded stack of `liftnav up`: every service as its own process, on loopback.

Two topologies, multicast scouting off in both:
- `mesh` (default): each process listens on its own loopback port and connects to every other
  one, so no router is needed;
- `router`: the deployment's topology (docker-compose.yml) — this process's session runs in
  router mode in place of zenohd and every service is a client of it.
Children run in their own process groups; stop() ends them with SIGTERM, then SIGKILL after a
grace period, so none is orphaned.
"""

import json
import logging
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from liftnav import keys
from liftnav.bus import ZenohSettings, open_session, wait_for_services

log = logging.getLogger(__name__)

SERVICES = ("mapper", "detector", "lifter", "planner", "gateway")
ENV_PREFIX = {
    "mapper": "MAPPER_",
    "detector": "DETECTOR_",
    "lifter": "LIFTER_",
    "planner": "PLANNER_",
    "gateway": "GATEWAY_",
}
REPO_ROOT = Path(__file__).resolve().parents[1]


def free_tcp_ports(count: int) -> list[int]:
    sockets = [socket.socket() for _ in range(count)]
    try:
        for s in sockets:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in sockets]
    finally:
        for s in sockets:
            s.close()


class LocalStack:
    def __init__(
        self,
        *,
        robot_id: str = "robot1",
        http_port: int = 8000,
        log_dir: Path,
        service_env: dict[str, dict[str, str]] | None = None,
        services: tuple[str, ...] = SERVICES,
        state_dir: Path | None = None,
        topology: str = "mesh",
    ) -> None:
        unknown = set(services) - set(SERVICES)
        if unknown:
            raise ValueError(f"unknown services {sorted(unknown)}; LiftNav has {', '.join(SERVICES)}")
        if topology not in ("mesh", "router"):
            raise ValueError(f"topology must be 'mesh' or 'router', not {topology!r}")
        self.services = services
        self.topology = topology
        self.state_dir = None if state_dir is None else Path(state_dir)
        self.robot_id = robot_id
        self.http_port = http_port
        self.log_dir = Path(log_dir)
        self.service_env = service_env or {}
        ports = free_tcp_ports(len(services) + 1)
        self._endpoints = {name: f"tcp/127.0.0.1:{port}" for name, port in zip((*services, "control"), ports)}
        self.processes: dict[str, subprocess.Popen] = {}
        self.session = None

    def endpoint(self, name: str) -> str:
        """The loopback endpoint a service (or "control", this process's session) listens on."""
        return self._endpoints[name]

    def zenoh_settings(self, name: str) -> ZenohSettings:
        me = self._endpoints[name]
        if self.topology == "router":
            if name == "control":
                return ZenohSettings(mode="router", listen=[me])
            return ZenohSettings(mode="client", connect=[self._endpoints["control"]])
        return ZenohSettings(mode="peer", listen=[me], connect=[e for e in self._endpoints.values() if e != me])

    def _env(self, name: str) -> dict[str, str]:
        prefix = ENV_PREFIX[name]
        zenoh_settings = self.zenoh_settings(name)
        env = dict(os.environ)
        env.update(
            {
                f"{prefix}ZENOH__MODE": zenoh_settings.mode,
                f"{prefix}ZENOH__LISTEN": json.dumps(zenoh_settings.listen),
                f"{prefix}ZENOH__CONNECT": json.dumps(zenoh_settings.connect),
                "PYTHONUNBUFFERED": "1",
            }
        )
        if name in ("mapper", "lifter"):
            env[f"{prefix}ROBOT_ID"] = self.robot_id
        if name == "mapper" and self.state_dir is not None:
            env["MAPPER_SNAPSHOT_DIR"] = str(self.state_dir / f"mapper-{self.robot_id}")
        if name == "lifter" and self.state_dir is not None:
            env["LIFTER_REGISTRY_PATH"] = str(self.state_dir / f"registry-{self.robot_id}.sqlite")
        if name == "gateway":
            env["GATEWAY_PORT"] = str(self.http_port)
        env.update(self.service_env.get(name, {}))
        return env

    def _spawn(self, name: str) -> None:
        with open(self.log_dir / f"{name}.log", "ab") as log_file:
            self.processes[name] = subprocess.Popen(
                [sys.executable, "-m", f"services.{name}"],
                cwd=REPO_ROOT,
                env=self._env(name),
                stdout=log_file,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
            )

    def _wait_alive(self, names: list[str], timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while True:
            self.check_alive()
            try:
                wait_for_services(self.session, names, timeout_s=1.0)
                return
            except TimeoutError as exc:
                if time.monotonic() > deadline:
                    raise TimeoutError(f"{exc}; logs in {self.log_dir}") from None

    def start(self, timeout_s: float = 90.0) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        if self.topology == "router":  # the router first: clients connect to it
            self.session = open_session(self.zenoh_settings("control"))
        for name in self.services:
            (self.log_dir / f"{name}.log").unlink(missing_ok=True)
            self._spawn(name)
        if self.session is None:
            self.session = open_session(self.zenoh_settings("control"))
        self._wait_alive(list(self.services), timeout_s)

    def restart(self, name: str, timeout_s: float = 60.0) -> None:
        """Starts a service again (after it died or was killed) on the same endpoint and waits for it."""
        process = self.processes[name]
        if process.poll() is None:
            raise RuntimeError(f"{name} is still running")
        self._spawn(name)
        # Wait for the new process's own token: the dead one's may linger until its link times out.
        token = keys.alive(name, f"{socket.gethostname()}-{self.processes[name].pid}")
        deadline = time.monotonic() + timeout_s
        while not any(r.ok is not None for r in self.session.liveliness().get(token, timeout=0.5)):
            self.check_alive()
            if time.monotonic() > deadline:
                raise TimeoutError(f"{name} did not come back within {timeout_s:.0f} s; logs in {self.log_dir}")
            time.sleep(0.05)

    def check_alive(self) -> None:
        for name, process in self.processes.items():
            if process.poll() is not None:
                raise RuntimeError(f"service {name} exited with code {process.returncode}:\n{self.log_tail(name)}")

    def log_tail(self, name: str, lines: int = 30) -> str:
        path = self.log_dir / f"{name}.log"
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:]) if path.exists() else ""

    def stop(self, grace_s: float = 10.0) -> None:
        for process in self.processes.values():
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGTERM)
        deadline = time.monotonic() + grace_s
        for name, process in self.processes.items():
            try:
                process.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                log.warning("service %s did not stop within %.0f s; killing it", name, grace_s)
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
        if self.session is not None:
            self.session.close()
            self.session = None

    def __enter__(self) -> "LocalStack":
        try:
            self.start()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
