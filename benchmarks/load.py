"""`liftnav bench load`: many goal requests from concurrent clients against the running stack
(the demo world mapped): every request must be answered with 2xx or a clean 429 / 503, none
lost; latency p50 / p99, answers by status, and the gateway's, navigator's and planner's memory
(VmRSS) before and after each round of `--requests`, so unbounded growth shows: the navigator
keeps at most NAVIGATOR_MAX_GOALS (1000) goal records, so its memory grows until the third
round's first few hundred goals and then holds."""

import json
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np
from tqdm import tqdm

from benchmarks.gateway import ROBOT, mapped_demo_stack
from benchmarks.process_usage import rss_mb

CLEAN = {201, 429, 503}


def _round(stack, args) -> tuple[list[tuple[int | str, float]], float]:
    """args.requests goals from args.clients concurrent clients: (status or error, ms) each, and the wall time."""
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
    try:
        with ThreadPoolExecutor(max_workers=args.clients) as pool:
            results = list(tqdm(pool.map(send, range(args.requests)), total=args.requests, desc="load", unit="req"))
    finally:
        for client in clients:
            client.close()
    return results, time.perf_counter() - started



def add_arguments(parser) -> None:
    """`liftnav bench load`'s arguments."""
    parser.add_argument("--requests", type=int, default=500, help="per round")
    parser.add_argument("--rounds", type=int, default=3, help="memory is read after each: growth must stop")
    parser.add_argument("--clients", type=int, default=25)
    parser.add_argument("--timeout-s", type=float, default=30.0, help="a request unanswered by then is lost")
    parser.add_argument("--log-dir", default="out/logs-bench-load")
    parser.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")


def run(args) -> dict:
    results, wall_s, rss = [], 0.0, []
    with mapped_demo_stack(Path(args.log_dir)) as stack:
        pids = {name: stack.processes[name].pid for name in ("gateway", "navigator", "planner")}
        rss.append({name: rss_mb(pid) for name, pid in pids.items()})
        for _ in range(args.rounds):
            round_results, round_s = _round(stack, args)
            results += round_results
            wall_s += round_s
            time.sleep(1.0)
            rss.append({name: rss_mb(pid) for name, pid in pids.items()})
        stack.check_alive()
    requests = args.requests * args.rounds
    statuses = Counter(str(status) for status, _ in results)
    answered = [ms for status, ms in results if isinstance(status, int)]
    total_mb = [sum(r.values()) for r in rss]
    result = {
        "requests": requests,
        "clients": args.clients,
        "rounds": args.rounds,
        "answered": len(answered),
        "lost": requests - len(answered),
        "unclean": sum(1 for status, _ in results if isinstance(status, int) and status not in CLEAN),
        "p50_ms": round(float(np.percentile(answered, 50)), 1) if answered else None,
        "p99_ms": round(float(np.percentile(answered, 99)), 1) if answered else None,
        "status_counts": dict(sorted(statuses.items())),
        "throughput_per_s": round(requests / wall_s, 1),
        "rss_before_mb": {k: round(v, 1) for k, v in rss[0].items()},
        "rss_after_mb": {k: round(v, 1) for k, v in rss[-1].items()},
        "rss_after_each_round_mb": [{k: round(v, 1) for k, v in r.items()} for r in rss[1:]],
        "rss_growth_mb": round(total_mb[-1] - total_mb[0], 1),
        "rss_growth_last_round_mb": round(total_mb[-1] - total_mb[-2], 1),
    }
    print(
        f"load benchmark: {args.rounds} rounds of {args.requests} 'go to the tv' goals from "
        f"{args.clients} concurrent clients, this machine"
    )
    print(
        f"  answered {result['answered']} (lost {result['lost']}, unclean {result['unclean']}), "
        f"statuses {result['status_counts']}, {result['throughput_per_s']} requests/s"
    )
    print(f"  latency p50 {result['p50_ms']} ms, p99 {result['p99_ms']} ms")
    print(f"  RSS before {result['rss_before_mb']} MB")
    for index, after in enumerate(result["rss_after_each_round_mb"], 1):
        print(f"  RSS after round {index}: {after} MB")
    print(f"  growth {result['rss_growth_mb']} MB in all, {result['rss_growth_last_round_mb']} MB in the last round")
    if args.json:
        print(json.dumps(result))
    return result
