"""The embedded stack of `liftnav up`: every service as its own process, on loopback.

Two topologies, multicast scouting off in both:
- `mesh` (default): each process listens on its own loopback port and connects to every other
  one, so no router is needed;
- `router`: the deployment's topology (docker-compose.yml) — this process's session runs in
  router mode in place of zenohd and every service is a client of it.
Children run in their own process groups; stop() ends them with SIGTERM, then SIGKILL after a
grace period, so none is orphaned. With `supervise=True` (`liftnav up`) a service that dies is
started again with back-off (supervision.py).

The gateway gets two tokens: `token` (write, every robot) and `read_token` (read-only, the
dashboard's link); `client()` is an HTTP client that sends one.
"""

import json
import logging
import os
import secrets
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx

from liftnav import keys
from liftnav.bus import ZenohSettings, declare_presence, declare_status, open_session
from liftnav.bus_acl import router_config
from liftnav.service_registry import BUILT_IN, default_services, spec
from liftnav.service_registry import services as registered_services
from liftnav.supervision import InstanceRecord, RestartPolicy, Supervisor

log = logging.getLogger(__name__)

SERVICES = tuple(s.name for s in BUILT_IN if not s.on_demand)  # LiftNav's own, started unless asked otherwise
REPO_ROOT = Path(__file__).resolve().parents[1]


LISTEN_PORTS_BELOW_EPHEMERAL = 12000  # how many ports below the kernel's ephemeral range listeners are taken from


def _ephemeral_low() -> int:
    """The lowest port the kernel gives outgoing connections (Linux; 32768 elsewhere)."""
    try:
        return int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return 32768


def free_tcp_ports(count: int) -> list[int]:
    """`count` ports free now on 127.0.0.1 for listeners that bind later, below the ephemeral range:
    a port the kernel picked (bind to 0) can go to another process's outgoing connection before
    its listener binds it (a lifter failed "Address already in use" beside a second stack)."""
    import random

    high = _ephemeral_low()
    low = max(1024, high - LISTEN_PORTS_BELOW_EPHEMERAL)
    chosen: list[int] = []
    for port in random.sample(range(low, high), k=min(high - low, 50 * count)):
        with socket.socket() as probe:
            try:
                probe.bind(("127.0.0.1", port))
            except OSError:
                continue
        chosen.append(port)
        if len(chosen) == count:
            return chosen
    raise RuntimeError(f"no {count} free TCP ports between {low} and {high} on 127.0.0.1")


def instance_name(service: str, robot_id: str, first_robot: str) -> str:
    """A process's name in the stack: the service's name, `mapper@robot2` for further robots."""
    return service if not spec(service).per_robot or robot_id == first_robot else f"{service}@{robot_id}"


class LocalStack:
    """robots: the fleet, each robot's own service settings ({robot: {service: {VAR: value}}});
    by default the one robot `robot_id` with `service_env`. state_dir: where the services keep
    their state (none: nowhere); robot_state_dirs: a robot's own folder for its per-robot
    services (its map, registry, splat), state_dir where a robot has none."""

    def __init__(
        self,
        *,
        robot_id: str = "robot1",
        http_port: int = 8000,
        log_dir: Path,
        service_env: dict[str, dict[str, str]] | None = None,
        services: tuple[str, ...] | None = None,
        state_dir: Path | None = None,
        robot_state_dirs: dict[str, Path] | None = None,
        topology: str = "mesh",
        robots: dict[str, dict[str, dict[str, str]]] | None = None,
        token: str | None = None,
        supervise: bool = False,
        restart_policy: RestartPolicy | None = None,
        tls_dir: Path | None = None,
        planner_shards: int = 1,
    ) -> None:
        services = tuple(services or default_services())  # by default every registered one not on demand
        unknown = set(services) - set(registered_services())
        if unknown:
            raise ValueError(f"unknown services {sorted(unknown)}; LiftNav has {', '.join(registered_services())}")
        if topology not in ("mesh", "router"):
            raise ValueError(f"topology must be 'mesh' or 'router', not {topology!r}")
        if tls_dir is not None and topology != "router":
            raise ValueError("TLS and the access-control list are the router topology's: give topology='router'")
        self.tls_dir = None if tls_dir is None else Path(tls_dir)
        if token is not None and len(token) < 16:
            raise ValueError("the gateway token must have 16 characters or more; leave it out and liftnav up makes one")
        self.services = services
        self.topology = topology
        self.state_dir = None if state_dir is None else Path(state_dir)  # the fleet's services' (and robots')
        self.robot_state_dirs = {robot: Path(d) for robot, d in (robot_state_dirs or {}).items()}  # a robot's own
        self.robots = robots or {robot_id: service_env or {}}
        self.robot_id = next(iter(self.robots))
        self.http_port = http_port
        self.log_dir = Path(log_dir)
        self._instances: dict[str, tuple[str, str]] = {}  # instance -> (service, robot)
        for robot in self.robots:
            for service in services:
                self._instances.setdefault(instance_name(service, robot, self.robot_id), (service, robot))
        self._planner_robots = self._shard_planners(planner_shards) if "planner" in services else {}
        ports = free_tcp_ports(len(self._instances) + 1)
        link = "tcp/127.0.0.1" if self.tls_dir is None else "tls/localhost"  # the router certificate's name
        self._endpoints = {name: f"{link}:{port}" for name, port in zip((*self._instances, "control"), ports)}
        self.processes: dict[str, subprocess.Popen] = {}
        self.session = None
        self.token = token or secrets.token_urlsafe(24)
        self.read_token = secrets.token_urlsafe(24)
        self.supervise = supervise
        self.restart_policy = restart_policy or RestartPolicy()
        self.supervisor: Supervisor | None = None
        self.start_failures: dict[str, str] = {}  # under supervision: instance -> why it could not start
        self._declared = []

    def _shard_planners(self, shards: int) -> dict[str, str]:
        """Replaces the one planner by `shards` planners, robots dealt to them in turn (README
        "More planners"); {instance: its PLANNER_ROBOTS}, {} for one planner serving all."""
        if shards < 1:
            raise ValueError(f"planner_shards must be 1 or more, got {shards}")
        if shards == 1:
            return {}
        robots = list(self.robots)
        if shards > len(robots):
            raise ValueError(f"{shards} planner shards for {len(robots)} robots: each shard needs a robot of its own")
        del self._instances["planner"]
        shard_robots = {}
        for k in range(shards):
            instance = f"planner#{k + 1}"
            self._instances[instance] = ("planner", robots[k])
            shard_robots[instance] = ",".join(robots[k::shards])
        return shard_robots

    def robot_of(self, instance: str) -> str | None:
        """The robot a per-robot instance (mapper, mapper@robot2 ...) serves; None for the fleet's own."""
        name, robot = self._instances[instance]
        return robot if spec(name).per_robot else None

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.http_port}"

    def client(self, *, read_only: bool = False, **kwargs) -> httpx.Client:
        """An HTTP client of the gateway that sends the write token (or the read-only one)."""
        token = self.read_token if read_only else self.token
        return httpx.Client(base_url=self.base_url, headers={"Authorization": f"Bearer {token}"}, **kwargs)

    def endpoint(self, name: str) -> str:
        """The loopback endpoint a service (or "control", this process's session) listens on."""
        return self._endpoints[name]

    def zenoh_settings(self, name: str) -> ZenohSettings:
        me = self._endpoints[name]
        if self.topology == "router":
            if name == "control":
                if self.tls_dir is None:
                    return ZenohSettings(mode="router", listen=[me])
                return ZenohSettings(mode="router", listen=[me], config_file=self.log_dir / "router.json5")
            client = ZenohSettings(mode="client", connect=[self._endpoints["control"]])
            if self.tls_dir is None:
                return client
            service = self._instances[name][0]
            return client.model_copy(
                update={
                    "tls_root_ca_certificate": self.tls_dir / "ca.pem",
                    "tls_certificate": self.tls_dir / f"{service}.pem",
                    "tls_private_key": self.tls_dir / f"{service}-key.pem",
                }
            )
        return ZenohSettings(mode="peer", listen=[me], connect=[e for e in self._endpoints.values() if e != me])

    def environment(self, instance: str) -> dict[str, str]:
        """The environment a service instance runs with (its settings, its bus endpoints)."""
        name, robot = self._instances[instance]
        service = spec(name)
        prefix = service.env_prefix
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        env.pop("LIFTNAV_TOKEN", None)  # the gateway gets its grants in GATEWAY_TOKENS; no other service a token
        for field, value in self.zenoh_settings(instance).model_dump(exclude_none=True).items():
            env[f"{prefix}ZENOH__{field.upper()}"] = json.dumps(value) if isinstance(value, list) else str(value)
        if service.per_robot:
            env[f"{prefix}ROBOT_ID"] = robot
        if self.state_dir is not None:
            base = self.robot_state_dirs.get(robot, self.state_dir) if service.per_robot else self.state_dir
            for setting, relative in service.state.items():
                env[setting] = str(base / relative.format(robot=robot))
        if service.serves_http:
            env[f"{prefix}PORT"] = str(self.http_port)
            env[f"{prefix}TOKENS"] = json.dumps(
                [
                    {"name": "operator", "token": self.token, "scope": "write"},
                    {"name": "dashboard", "token": self.read_token, "scope": "read"},
                ]
            )
        if instance in self._planner_robots:
            env["PLANNER_ROBOTS"] = self._planner_robots[instance]
        env.update(self.robots[robot].get(name, {}))
        return env

    def _spawn(self, instance: str) -> subprocess.Popen:
        name, _ = self._instances[instance]
        with open(self.log_dir / f"{instance}.log", "ab") as log_file:
            self.processes[instance] = process = subprocess.Popen(
                [sys.executable, "-m", spec(name).module],
                cwd=REPO_ROOT,
                env=self.environment(instance),
                stdout=log_file,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
            )
        return process

    def _wait_alive(self, timeout_s: float) -> None:
        """Until every process's own presence token is up. Under supervision a process that exits
        as it starts is not waited for: its sentence goes into start_failures and the supervisor
        takes it over (one that cannot start with its settings stays down); otherwise it raises."""
        host = socket.gethostname()
        expected = {keys.alive(self._instances[i][0], f"{host}-{p.pid}"): i for i, p in self.processes.items()}
        deadline = time.monotonic() + timeout_s
        while True:
            if self.supervise:
                for instance, process in self.processes.items():
                    if process.poll() is not None and instance not in self.start_failures:
                        self.start_failures[instance] = self.start_failure(instance)
            else:
                self.check_alive()
            seen = {str(r.ok.key_expr) for r in self.session.liveliness().get(keys.ALIVE_ALL, timeout=1.0) if r.ok}
            waited = {token: instance for token, instance in expected.items() if instance not in self.start_failures}
            missing = sorted(instance for token, instance in waited.items() if token not in seen)
            if not missing:
                return
            if time.monotonic() > deadline:
                raise TimeoutError(f"services not alive after {timeout_s:.0f} s: {missing}; logs in {self.log_dir}")
            time.sleep(0.1)

    def start(self, timeout_s: float = 90.0) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        if self.topology == "router":  # the router first: clients connect to it
            if self.tls_dir is not None:  # zenohd's config in the deployment: mutual TLS and the ACL
                config = router_config(listen=self.endpoint("control"), certs_dir=str(self.tls_dir))
                (self.log_dir / "router.json5").write_text(json.dumps(config, indent=2))
            self.session = open_session(self.zenoh_settings("control"))
        for instance in self._instances:
            (self.log_dir / f"{instance}.log").unlink(missing_ok=True)
            self._spawn(instance)
        if self.session is None:
            self.session = open_session(self.zenoh_settings("control"))
        self._wait_alive(timeout_s)
        if self.supervise:  # the services that could not start too: the supervisor says and does what follows
            records = {
                name: InstanceRecord(service=service, robot_id=robot, process=self.processes[name])
                for name, (service, robot) in self._instances.items()
            }
            self.supervisor = Supervisor(records, self._spawn, self.restart_policy)
            self.supervisor.step()  # the ones that could not start are failed or backing off from the start
            self.supervisor.start()
            self._declared = [
                declare_presence(self.session, "supervisor"),
                declare_status(self.session, "supervisor", lambda: {"robot_id": "*", **self.supervisor.describe()}),
            ]

    def restart(self, name: str, timeout_s: float = 60.0) -> None:
        """Starts a service again (after it died or was killed) on the same endpoint and waits for it."""
        if self.supervisor is not None:
            raise RuntimeError("the supervisor restarts services of this stack: use wait_restarted()")
        if self.processes[name].poll() is None:
            raise RuntimeError(f"{name} is still running")
        self._spawn(name)
        self._wait_token(name, timeout_s)

    def wait_restarted(self, name: str, old_pid: int, timeout_s: float = 60.0) -> None:
        """Until the supervisor has started `name` again (a pid other than old_pid) and it is up."""
        deadline = time.monotonic() + timeout_s
        while self.processes[name].pid == old_pid:
            if time.monotonic() > deadline:
                raise TimeoutError(f"the supervisor did not restart {name} within {timeout_s:.0f} s")
            time.sleep(0.05)
        self._wait_token(name, max(1.0, deadline - time.monotonic()))

    def _wait_token(self, name: str, timeout_s: float) -> None:
        # The new process's own token: the dead one's may linger until its link times out.
        process = self.processes[name]
        token = keys.alive(self._instances[name][0], f"{socket.gethostname()}-{process.pid}")
        deadline = time.monotonic() + timeout_s
        while not any(r.ok is not None for r in self.session.liveliness().get(token, timeout=0.5)):
            if process.poll() is not None:
                raise RuntimeError(f"{name} exited with code {process.returncode}:\n{self.log_tail(name)}")
            if time.monotonic() > deadline:
                raise TimeoutError(f"{name} did not come back within {timeout_s:.0f} s; logs in {self.log_dir}")
            time.sleep(0.05)

    def logged_errors(self, instance: str) -> list[str]:
        """The messages of the ERROR lines in an instance's log (the format of service_runtime's
        configure_logging: "<time> <service> ERROR <logger>: <message>"), oldest first."""
        lines = self.log_tail(instance, lines=200).splitlines()
        return [line.split(" ERROR ", 1)[1].split(": ", 1)[-1] for line in lines if " ERROR " in line]

    def start_failure(self, instance: str) -> str:
        """One sentence for a service that exited as it started: which, what it could not do (its
        log's last error line, where the services put the sentence; any traceback stays there)."""
        errors = self.logged_errors(instance)
        reason = errors[-1].removeprefix("cannot start: ") if errors else None
        reason = reason or f"it exited with code {self.processes[instance].returncode}"
        return f"{instance} could not start: {reason} (its log: {self.log_dir / f'{instance}.log'})"

    def set_aside_at_start(self) -> dict[str, list[str]]:
        """instance -> the sentences its log has for state it found unfit at start and moved aside
        (a damaged registry or goal store, a map snapshot of other map settings)."""
        found = {i: [m for m in self.logged_errors(i) if "moved it aside to" in m] for i in self.processes}
        return {instance: sentences for instance, sentences in found.items() if sentences}

    def service_status(self, service: str, robot_id: str | None = None, timeout_s: float = 5.0) -> dict:
        """A service's status answer (its robot's, for a per-robot service); TimeoutError if none."""
        for reply in self.session.get(keys.status(service, "*"), timeout=timeout_s):
            if reply.ok is not None:
                status = json.loads(reply.ok.payload.to_bytes())
                if robot_id is None or status.get("robot_id") == robot_id:
                    return status
        raise TimeoutError(f"the {service} of {robot_id or 'any robot'} did not answer its status within {timeout_s} s")

    def check_alive(self) -> None:
        for name, process in self.processes.items():
            if process.poll() is not None:
                raise RuntimeError(f"service {name} exited with code {process.returncode}:\n{self.log_tail(name)}")

    def log_tail(self, name: str, lines: int = 30) -> str:
        path = self.log_dir / f"{name}.log"
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:]) if path.exists() else ""

    def stop(self, grace_s: float = 10.0) -> None:
        if self.supervisor is not None:
            self.supervisor.stop()
        for declared in self._declared:
            declared.undeclare()
        self._declared = []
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
