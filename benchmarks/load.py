"""`liftnav bench load`: many goal requests from concurrent clients against the running stack
(the demo world mapped): every request must be answered with 2xx or a clean 429 / 503, none
lost; latency p50 / p99, answers by status, and the gateway's and planner's memory before and
after (VmRSS), so unbounded growth shows."""

import json
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np
from tqdm import tqdm

from benchmarks.gateway import ROBOT, mapped_demo_stack

CLEAN = {201, 429, 503}


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError(f"no VmRSS for process {pid}")


def run(args) -> dict:
    with mapped_demo_stack(Path(args.log_dir)) as stack:
        pids = {name: stack.processes[name].pid for name in ("gateway", "planner")}
        before = {name: rss_mb(pid) for name, pid in pids.items()}
        clients = [stack.client(timeout=args.timeout_s) for _ in range(args.clients)]

        def send(index: int) -> tuple[int | str, float]:
            client = clients[index % args.clients]
            started = time.perf_counter()
            try:
                response = client.post(f"/v1/robots/{ROBOT}/goals", json={"query": "go to the tv"})
                return response.status_code, (time.perf_counter() - started) * 1000
            except httpx.HTTPError as exc:
                return type(exc).__name__, (time.perf_counter() - started) * 1000

        started = time.perf_counter()
        with ThreadPoolExecutor(max_workers=args.clients) as pool:
            results = list(tqdm(pool.map(send, range(args.requests)), total=args.requests, desc="load", unit="req"))
        wall_s = time.perf_counter() - started
        for client in clients:
            client.close()
        time.sleep(1.0)
        after = {name: rss_mb(pid) for name, pid in pids.items()}
        stack.check_alive()
    statuses = Counter(str(status) for status, _ in results)
    answered = [ms for status, ms in results if isinstance(status, int)]
    result = {
        "requests": args.requests,
        "clients": args.clients,
        "answered": len(answered),
        "lost": args.requests - len(answered),
        "unclean": sum(1 for status, _ in results if isinstance(status, int) and status not in CLEAN),
        "p50_ms": round(float(np.percentile(answered, 50)), 1) if answered else None,
        "p99_ms": round(float(np.percentile(answered, 99)), 1) if answered else None,
        "status_counts": dict(sorted(statuses.items())),
        "throughput_per_s": round(args.requests / wall_s, 1),
        "rss_before_mb": {k: round(v, 1) for k, v in before.items()},
        "rss_after_mb": {k: round(v, 1) for k, v in after.items()},
        "rss_growth_mb": round(sum(after.values()) - sum(before.values()), 1),
    }
    print(f"load benchmark: {args.requests} 'go to the tv' goals from {args.clients} concurrent clients, this machine")
    print(
        f"  answered {result['answered']} (lost {result['lost']}, unclean {result['unclean']}), "
        f"statuses {result['status_counts']}, {result['throughput_per_s']} requests/s"
    )
    print(f"  latency p50 {result['p50_ms']} ms, p99 {result['p99_ms']} ms")
    print(
        f"  RSS before {result['rss_before_mb']} MB, after {result['rss_after_mb']} MB "
        f"(growth {result['rss_growth_mb']} MB)"
    )
    if args.json:
        print(json.dumps(result))
    return result
