"""`liftnav bench soak`: the whole stack for `--minutes`, as a deployment lives it.

- The deployment's topology (this process is the Zenoh router, every service a client of it),
  supervised as `liftnav up` runs it, its state on a small tmpfs of its own (`--state-mb`).
- A robot that reconnects: `--reconnects` runs of `liftnav play` (each its own process and Zenoh
  session) replay the demo world, spread over the run.
- Goals at a steady rate (`--goal-rate-hz`, "go to the tv"), each answered or lost.
- Faults on a schedule: the newest map snapshot truncated and the mapper killed; the registry
  overwritten and the lifter killed; the lifter killed and its registry's disk made read-only
  for `--fault-s` (Linux refuses to make a disk read-only under a process writing to it, so the
  lifter meets it as it starts again); the state disk full for `--fault-s` (the gateway's goal
  store and the mapper's snapshots on it). Each must be survived with its log line.

Reports per service RSS growth (MB/min, least squares over each process's samples after its first
minute) and open files, lost requests (no HTTP answer), answers by status (5xx other than a 503
or 507 with a sentence count as unclean), phantom objects (not matching the world's ground
truth), map-version regressions (the mapper's status going back), the registry after the last
replay against the one after the first replay (and, when the registry fault started it afresh,
after the first replay that followed), and the time to recover from each fault (until the
service is back and a goal succeeds again).
"""

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import numpy as np

from benchmarks.lifting import match
from benchmarks.process_usage import rss_mb
from benchmarks.soak_figures import draw_memory, write_samples
from benchmarks.tmpfs import Tmpfs
from liftnav import keys
from liftnav_tools.argument_types import positive_float, positive_int
from liftnav_tools.sim.cache import rendered_world, world_service_env
from liftnav_tools.stack import LocalStack, free_tcp_ports

ROBOT = "robot1"
REGISTRY_FILE = f"registry-{ROBOT}.sqlite"
SAMPLE_PERIOD_S = 5.0
WARM_UP_S = 60.0  # growth is judged after each process's first minute
CLEAN_5XX = {503, 507}  # a service restarting, a disk that cannot take the write: fine with a sentence


def open_files(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/fd"))


@dataclass
class Sample:
    t_s: float
    pid: int
    rss_mb: float
    open_files: int


class Sampler(threading.Thread):
    """Memory and open files of every stack process (and of this one, the router), and the
    mapper's map version, every SAMPLE_PERIOD_S."""

    def __init__(self, stack: LocalStack, started: float, stop: threading.Event) -> None:
        super().__init__(daemon=True)
        self.stack, self.started, self.stop = stack, started, stop
        self.samples: dict[str, list[Sample]] = {}
        self.map_versions: list[tuple[float, int]] = []

    def run(self) -> None:
        while not self.stop.wait(SAMPLE_PERIOD_S):
            now = time.monotonic() - self.started
            pids = {name: process.pid for name, process in self.stack.processes.items()}
            pids["router (this process)"] = os.getpid()
            for name, pid in pids.items():
                with contextlib.suppress(OSError, RuntimeError):  # a process between death and restart
                    self.samples.setdefault(name, []).append(Sample(now, pid, rss_mb(pid), open_files(pid)))
            for reply in self.stack.session.get(keys.status("mapper", "*"), timeout=2.0):
                if reply.ok is not None:
                    status = json.loads(reply.ok.payload.to_bytes())
                    if status.get("robot_id") == ROBOT:
                        self.map_versions.append((now, int(status["map_version"])))


@dataclass
class Answer:
    t_s: float
    status: int | str  # the HTTP status, or the error's name when none came
    detail: str


class Goals(threading.Thread):
    """'go to the tv' at a steady rate; every answer kept."""

    def __init__(self, stack: LocalStack, rate_hz: float, started: float, stop: threading.Event) -> None:
        super().__init__(daemon=True)
        self.stack, self.period_s, self.started, self.stop = stack, 1.0 / max(rate_hz, 1e-9), started, stop
        self.answers: list[Answer] = []

    def run(self) -> None:
        with self.stack.client(timeout=30.0) as client:
            next_s = time.monotonic()
            while not self.stop.is_set():
                now = time.monotonic() - self.started
                try:
                    response = client.post(f"/v1/robots/{ROBOT}/goals", json={"query": "go to the tv"})
                    detail = response.json().get("detail", "") if response.status_code >= 400 else ""
                    self.answers.append(Answer(now, response.status_code, str(detail)))
                except (httpx.HTTPError, ValueError) as exc:
                    self.answers.append(Answer(now, type(exc).__name__, str(exc)))
                next_s += self.period_s
                self.stop.wait(max(0.0, next_s - time.monotonic()))

    def first_success_after(self, t_s: float) -> float | None:
        return next((a.t_s for a in self.answers if a.t_s >= t_s and a.status == 201), None)


@dataclass
class Fault:
    name: str
    at_fraction: float  # of the run
    expect: list[tuple[str, str]]  # (instance, a phrase of its log line): one at least must be there
    injected_s: float | None = None
    cleared_s: float | None = None
    recovered_after_clear_s: float | None = None  # from the fault's end (the service back, the disk fixed)
    answers_during: dict[str, int] = field(default_factory=dict)  # goal answers by status while it lasted
    lines: list[str] = field(default_factory=list)
    skipped: str = ""  # why, when it could not be injected
    notes: list[str] = field(default_factory=list)


def _kill(stack: LocalStack, instance: str) -> int:
    pid = stack.processes[instance].pid
    os.killpg(pid, signal.SIGKILL)
    return pid


def _inject(fault: Fault, stack: LocalStack, disks: dict[str, Tmpfs], run_s, fault_s: float) -> None:
    fault.injected_s = run_s()
    state, registry_dir = disks["state"].path, disks["registry"].path
    if fault.name == "truncated newest snapshot, mapper killed":
        # Killed first, then the newest snapshot truncated: a save the mapper had under way when
        # the snapshot was truncated first became the newest, and the fault hit nothing.
        process = stack.processes["mapper"]
        old = _kill(stack, "mapper")
        process.wait()
        snapshots = sorted((state / f"mapper-{ROBOT}").glob("snapshot-*[0-9]"), key=lambda p: int(p.name.split("-")[1]))
        if len(snapshots) < 2:
            fault.skipped = f"only {len(snapshots)} snapshot(s) on disk; nothing to fall back to"
        else:
            tsdf = snapshots[-1] / "tsdf.npz"
            tsdf.write_bytes(tsdf.read_bytes()[: tsdf.stat().st_size // 2])
            fault.notes.append(f"truncated {tsdf}")
        stack.wait_restarted("mapper", old, timeout_s=120)
    elif fault.name == "registry overwritten, lifter killed":
        old = _kill(stack, "lifter")
        for companion in registry_dir.glob("*.sqlite-*"):
            companion.unlink()
        (registry_dir / REGISTRY_FILE).write_bytes(b"not a database" * 500)
        stack.wait_restarted("lifter", old, timeout_s=120)
    elif fault.name == "registry disk read-only, lifter killed":
        old = _kill(stack, "lifter")
        stack.processes["lifter"].wait()  # no writer left: the disk may be made read-only
        disks["registry"].read_only(True)
        stack.wait_restarted("lifter", old, timeout_s=120)
        time.sleep(fault_s)
        disks["registry"].read_only(False)
    elif fault.name == "state disk full":
        filler = disks["state"].fill()
        # One write is asked for while the disk is full: the periodic snapshot and the goal records
        # fall inside a short window only by chance.
        for reply in stack.session.get(keys.map_snapshot(ROBOT), timeout=10.0):
            answer = "saved" if reply.ok is not None else reply.err.payload.to_string()
            fault.notes.append(f"a map snapshot asked for on the full disk: {answer}")
        time.sleep(fault_s)
        filler.unlink()
    fault.cleared_s = run_s()


def _log_lines(stack: LocalStack, fault: Fault) -> list[str]:
    """The first line of each expected phrase in its instance's log (written after the injection)."""
    found = []
    for instance, phrase in fault.expect:
        path = stack.log_dir / f"{instance}.log"
        lines = path.read_text(errors="replace").splitlines() if path.exists() else []
        found += [f"{instance}: {line.strip()}" for line in lines if phrase in line][:1]
    return found


def _objects(stack: LocalStack) -> list[dict]:
    with stack.client(timeout=10.0) as client:
        response = client.get(f"/v1/robots/{ROBOT}/objects")
        return response.json() if response.status_code == 200 else []


def _same_registry(a: list[dict], b: list[dict]) -> bool:
    return sorted((o["id"], o["label"]) for o in a) == sorted((o["id"], o["label"]) for o in b)


@dataclass
class _Obj:  # what match() reads of an object
    id: int
    label: str
    centroid_world_m: tuple


def _phantoms(objects: list[dict], truth: list[dict]) -> list[dict]:
    instances = [_Obj(o["id"], o["label"], tuple(o["centroid"])) for o in objects]
    matched = {i.id for i, _ in match(instances, truth)}
    return [o for o in objects if o["id"] not in matched]


def _growth(samples: list[Sample]) -> list[dict]:
    """Per process (pid) of one service: MB/min after its first minute, open files then."""
    rows = []
    for pid in dict.fromkeys(s.pid for s in samples):
        mine = [s for s in samples if s.pid == pid]
        settled = [s for s in mine if s.t_s - mine[0].t_s >= WARM_UP_S]
        row = {
            "pid": pid,
            "from_s": round(mine[0].t_s),
            "to_s": round(mine[-1].t_s),
            "rss_mb": round(mine[-1].rss_mb, 1),
        }
        if len(settled) >= 3:
            t_min = np.array([s.t_s for s in settled]) / 60
            row["rss_mb_per_min"] = round(float(np.polyfit(t_min, [s.rss_mb for s in settled], 1)[0]), 2)
            row["open_files"] = [settled[0].open_files, max(s.open_files for s in settled), settled[-1].open_files]
        rows.append(row)
    return rows



def add_arguments(parser) -> None:
    """`liftnav bench soak`'s arguments."""
    parser.add_argument("--minutes", type=positive_float, default=10.0)
    parser.add_argument("--reconnects", type=positive_int, default=40, help="liftnav play runs, spread over the run")
    parser.add_argument("--goal-rate-hz", type=float, default=1.0, help="0: no goals")
    parser.add_argument("--no-faults", action="store_true", help="leaks alone: inject no faults")
    parser.add_argument("--rate-hz", type=float, default=10.0, help="each replay's frame rate")
    parser.add_argument("--fault-s", type=float, default=20.0, help="how long the read-only and full faults last")
    parser.add_argument("--snapshot-interval-s", type=float, default=20.0, help="the mapper's, for the run")
    parser.add_argument("--state-mb", type=positive_int, default=256, help="the state folder's tmpfs")
    parser.add_argument("--max-goals", type=positive_int, default=100, help="goal records the navigator keeps")
    parser.add_argument("--out-dir", default="out/soak", help="logs/ and the state folder go here")
    parser.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")


def run(args) -> dict:
    out = Path(args.out_dir).resolve()
    shutil.rmtree(out / "logs", ignore_errors=True)
    dataset = rendered_world("demo")
    truth = json.loads((dataset / "objects.json").read_text())
    run_s_total = args.minutes * 60
    env = world_service_env("demo")
    env["mapper"] = {**env.get("mapper", {}), "MAPPER_SNAPSHOT_INTERVAL_S": str(args.snapshot_interval_s)}
    # The navigator keeps a bounded number of goal records: a small bound is reached in the first
    # minutes, so that growth after it is a leak and not the records filling up.
    env["navigator"] = {**env.get("navigator", {}), "NAVIGATOR_MAX_GOALS": str(args.max_goals)}
    faults = [
        Fault("truncated newest snapshot, mapper killed", 0.25, [("mapper", "could not be read")]),
        Fault("registry overwritten, lifter killed", 0.40, [("lifter", "the object registry")]),
        Fault("registry disk read-only, lifter killed", 0.55, [("lifter", "could not write the object registry")]),
        Fault(
            "state disk full",
            0.70,
            [("mapper", "could not write the map snapshot"), ("navigator", "could not write the goal records")],
        ),
    ]
    if args.no_faults:
        faults = []
    replays, registry_after, stop = [], [], threading.Event()
    state = out / "state"
    with Tmpfs(state, args.state_mb) as state_disk, Tmpfs(state / "lifter", 64) as registry_disk:
        disks = {"state": state_disk, "registry": registry_disk}
        for disk in disks.values():
            if not disk.mounted:
                print(f"soak: {disk.why_not}; the read-only and disk-full faults are skipped", flush=True)
                for fault in faults[2:]:
                    fault.skipped = disk.why_not
        env["lifter"] = {**env.get("lifter", {}), "LIFTER_REGISTRY_PATH": str(registry_disk.path / REGISTRY_FILE)}
        stack = LocalStack(
            robot_id=ROBOT,
            http_port=free_tcp_ports(1)[0],
            log_dir=out / "logs",
            service_env=env,
            state_dir=state,
            topology="router",
            supervise=True,
        )
        with stack:
            started = time.monotonic()

            def run_s() -> float:
                return time.monotonic() - started

            sampler, goals = Sampler(stack, started, stop), Goals(stack, args.goal_rate_hz, started, stop)
            sampler.start()
            if args.goal_rate_hz > 0:
                goals.start()
            pending = list(faults)
            period_s = run_s_total / args.reconnects
            player = [sys.executable, "-m", "liftnav_tools.cli", "play", str(dataset), "--robot", ROBOT]
            player += ["--mode", "client", "--connect", stack.endpoint("control"), "--rate-hz", str(args.rate_hz)]
            registry_reset_at = None
            n = 0
            # Faults and replays when they are due, a fault first; every fault and replay runs, late if need be.
            while run_s() < run_s_total or n < args.reconnects or pending:
                if pending and run_s() >= pending[0].at_fraction * run_s_total:
                    fault = pending.pop(0)
                    if not fault.skipped:
                        print(f"soak {run_s():6.0f} s: fault: {fault.name}", flush=True)
                        _inject(fault, stack, disks, run_s, args.fault_s)
                        if fault.name.startswith("registry overwritten"):
                            registry_reset_at = len(registry_after)
                elif n < args.reconnects and run_s() >= n * period_s:
                    n += 1
                    replay_started = run_s()
                    result = subprocess.run(player, capture_output=True, text=True)
                    replays.append({"n": n, "started_s": round(replay_started, 1), "rc": result.returncode})
                    if result.returncode != 0:
                        print(f"soak: replay {n} exited {result.returncode}: {result.stderr[-500:]}", flush=True)
                    time.sleep(1.5)  # the lifter clusters what waits once the stream pauses
                    registry_after.append(_objects(stack))
                    print(
                        f"soak {run_s():6.0f} s: replay {n}/{args.reconnects} done, "
                        f"{len(registry_after[-1])} objects, {len(goals.answers)} goals sent",
                        flush=True,
                    )
                else:
                    time.sleep(0.2)
            time.sleep(2.0)
            stop.set()
            if goals.is_alive():
                goals.join(timeout=40)
            sampler.join(timeout=10)
            for fault in faults:
                if not fault.skipped and fault.cleared_s is not None:
                    fault.lines = _log_lines(stack, fault)
                    back = goals.first_success_after(fault.cleared_s)
                    if back is not None:
                        fault.recovered_after_clear_s = round(back - fault.cleared_s, 1)
                    during = [a for a in goals.answers if fault.injected_s <= a.t_s <= fault.cleared_s]
                    fault.answers_during = dict(sorted(Counter(str(a.status) for a in during).items()))
            supervisor = stack.supervisor.describe()
            stack.check_alive()
    csv_path = write_samples(out / "samples.csv", sampler.samples)
    picture = draw_memory(
        out / "soak-memory.png",
        sampler.samples,
        faults,
        f"soak: {args.minutes} min, {args.reconnects} reconnecting replays, goals at {args.goal_rate_hz} Hz",
    )
    result = _report(args, faults, replays, registry_after, registry_reset_at, sampler, goals, truth, supervisor)
    for name, row in result["rss_steps_mb"].items():
        print(f"  RSS change across '{name}' (before it to a minute after it): {row}")
    print(f"  samples in {csv_path}, the picture in {picture}")
    if args.json:
        print(json.dumps(result))
    return result


def _steps(samples: dict[str, list[Sample]], faults: list[Fault]) -> dict[str, dict[str, float]]:
    """Per fault, each surviving process's RSS change from just before it to a minute after it
    ended (a process the fault restarted is left out: it started afresh)."""
    steps = {}
    for fault in faults:
        if fault.skipped or fault.cleared_s is None:
            continue
        row = {}
        for name, rows in samples.items():
            before = [s for s in rows if s.t_s <= fault.injected_s]
            after = [s for s in rows if s.t_s >= fault.cleared_s + WARM_UP_S]
            if before and after and before[-1].pid == after[0].pid:
                row[name] = round(after[0].rss_mb - before[-1].rss_mb, 1)
        steps[fault.name] = row
    return steps


def _report(args, faults, replays, registry_after, registry_reset_at, sampler, goals, truth, supervisor) -> dict:
    statuses = Counter(str(a.status) for a in goals.answers)
    lost = [a for a in goals.answers if isinstance(a.status, str)]
    unclean = [a for a in goals.answers if isinstance(a.status, int) and a.status >= 500]
    unclean = [a for a in unclean if a.status not in CLEAN_5XX or not a.detail]
    versions = [v for _, v in sampler.map_versions]
    regressions = sum(1 for a, b in zip(versions, versions[1:]) if b < a)
    final = registry_after[-1] if registry_after else []
    reference = registry_after[registry_reset_at] if registry_reset_at is not None else registry_after[0]
    growth = {name: _growth(samples) for name, samples in sorted(sampler.samples.items())}
    result = {
        "minutes": args.minutes,
        "reconnects": args.reconnects,
        "replays_ok": sum(1 for r in replays if r["rc"] == 0),
        "goals": len(goals.answers),
        "lost": len(lost),
        "unclean_5xx": len(unclean),
        "status_counts": dict(sorted(statuses.items())),
        "clean_5xx_details": sorted({a.detail[:120] for a in goals.answers if a.status in CLEAN_5XX}),
        "unclean_5xx_details": [f"{a.t_s:.1f} s: {a.status} {a.detail[:200]}" for a in unclean],
        "objects_after_first_replay": sorted((o["id"], o["label"]) for o in registry_after[0])
        if registry_after
        else [],
        "objects_at_end": sorted((o["id"], o["label"]) for o in final),
        "phantoms_at_end": [(o["id"], o["label"]) for o in _phantoms(final, truth)],
        "registry_same_as_after_first_replay": bool(registry_after) and _same_registry(registry_after[0], final),
        "registry_same_as_after_first_replay_since_reset": _same_registry(reference, final),
        "map_version_regressions": regressions,
        "map_version_range": [min(versions), max(versions)] if versions else [],
        "restarts": {name: r["restarts"] for name, r in supervisor["instances"].items()},
        "growth": growth,
        "rss_steps_mb": _steps(sampler.samples, faults),
        "faults": [
            {
                "name": f.name,
                "injected_s": None if f.injected_s is None else round(f.injected_s, 1),
                "lasted_s": None if f.cleared_s is None else round(f.cleared_s - f.injected_s, 1),
                "answers_during": f.answers_during,
                "recovered_after_clear_s": f.recovered_after_clear_s,
                "log_lines": f.lines,
                "skipped": f.skipped,
                "notes": f.notes,
            }
            for f in faults
        ],
    }
    print(
        f"soak benchmark: {args.minutes} min, {args.reconnects} reconnecting replays of the demo world "
        f"({result['replays_ok']} ran to the end), goals at {args.goal_rate_hz} Hz, this machine"
    )
    print(
        f"  goals {result['goals']}: lost {result['lost']}, unclean 5xx {result['unclean_5xx']},"
        f" by status {result['status_counts']}"
    )
    for detail in result["clean_5xx_details"]:
        print(f"    503/507 said: {detail}")
    for detail in result["unclean_5xx_details"]:
        print(f"    unclean: {detail}")
    for name, rows in growth.items():
        for row in rows:
            slope = row.get("rss_mb_per_min")
            text = (
                "under a minute of samples" if slope is None else f"{slope:+.2f} MB/min, open files {row['open_files']}"
            )
            print(
                f"  {name:22s} pid {row['pid']:<7d} {row['from_s']:4d}-{row['to_s']:4d} s:"
                f" {row['rss_mb']:7.1f} MB, {text}"
            )
    print(f"  map versions {result['map_version_range']}, regressions {regressions}; restarts {result['restarts']}")
    print(f"  objects after the first replay: {result['objects_after_first_replay']}")
    print(f"  objects at the end:             {result['objects_at_end']}; phantoms {result['phantoms_at_end']}")
    print(
        f"  registry at the end same as after the first replay: {result['registry_same_as_after_first_replay']}; "
        "as after the first replay since the registry fault: "
        f"{result['registry_same_as_after_first_replay_since_reset']}"
    )
    for fault in result["faults"]:
        if fault["skipped"]:
            print(f"  fault '{fault['name']}': skipped: {fault['skipped']}")
            continue
        print(
            f"  fault '{fault['name']}' at {fault['injected_s']} s for {fault['lasted_s']} s: goal answers meanwhile "
            f"{fault['answers_during']}; a goal succeeded {fault['recovered_after_clear_s']} s after it ended"
        )
        for line in fault["log_lines"] or ["NO EXPECTED LOG LINE FOUND"]:
            print(f"    {line}")
    return result
