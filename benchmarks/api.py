"""Latency of POST /api/element/curve under concurrent clients.

Starts ``magsea serve`` (uvicorn, one process) on a free loopback port with a fresh
SQLite file, then runs 20 concurrent httpx clients that each post the preset design
with an override (401 points, default method) for a fixed number of requests. Prints
p50/p95/p99 latency and throughput, and compares them with baselines measured in the
same run:

- ``GET /api/health`` under the same load (the framework and database floor),
- one client posting sequentially (no queueing),
- the core's ``element_report`` called in this process (the computation alone).

Target: p95 <= 30 ms at 20 clients.

Usage: ``python benchmarks/api.py [--clients 20] [--requests 50]``
"""

from __future__ import annotations

import argparse
import asyncio
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np

from magsea.core.presets import get_preset
from magsea.core.report import element_report

BODY = {"preset": "okken2021-prototype", "design": {"outer_radius_m": 0.065}}
TARGET_P95_MS = 30.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start_server(data_dir: Path, port: int) -> subprocess.Popen[bytes]:
    cmd = [
        sys.executable, "-c", "from magsea.cli import main; raise SystemExit(main())",
        "serve", "--host", "127.0.0.1", "--port", str(port), "--data-dir", str(data_dir),
        "--log-level", "warning",
    ]  # fmt: skip
    env = {**os.environ, "MAGSEA_FRONTEND_DIR": str(data_dir / "no-frontend")}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/health", timeout=1).status_code == 200:
                return proc
        except httpx.HTTPError:
            pass
        if proc.poll() is not None:
            raise RuntimeError("magsea serve exited during start-up")
        time.sleep(0.1)
    proc.terminate()
    raise RuntimeError("magsea serve did not start")


async def _load(
    url: str,
    method: str,
    path: str,
    body: dict | None,
    clients: int,
    requests: int,
    interval_s: float = 0.0,
) -> tuple[list[float], float]:
    """Run ``clients`` concurrent clients; each sends ``requests`` requests, one every
    ``interval_s`` (0: back to back, a closed loop that saturates the server)."""
    latencies: list[float] = []
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=url, limits=limits, timeout=60) as client:

        async def one_client(offset: float) -> None:
            await asyncio.sleep(offset)
            next_at = time.perf_counter()
            for _ in range(requests):
                start = time.perf_counter()
                response = await client.request(method, path, json=body)
                latencies.append(time.perf_counter() - start)
                response.raise_for_status()
                next_at += interval_s
                await asyncio.sleep(max(0.0, next_at - time.perf_counter()))

        # Warm-up: connections, caches, the first evaluation.
        await asyncio.gather(*(client.request(method, path, json=body) for _ in range(clients)))
        start = time.perf_counter()
        await asyncio.gather(*(one_client(interval_s * i / clients) for i in range(clients)))
        wall = time.perf_counter() - start
    return latencies, wall


def _cpu_s(pid: int) -> float:
    """User + system CPU time of a process, from /proc (Linux)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _summary(name: str, latencies: list[float], wall: float | None = None) -> dict[str, float]:
    ms = np.asarray(latencies) * 1e3
    out = {
        "p50": float(np.percentile(ms, 50)),
        "p95": float(np.percentile(ms, 95)),
        "p99": float(np.percentile(ms, 99)),
    }
    rate = f", {len(latencies) / wall:7.1f} req/s" if wall else ""
    print(
        f"{name:<44} p50 {out['p50']:7.2f} ms  p95 {out['p95']:7.2f} ms  "
        f"p99 {out['p99']:7.2f} ms  (n={len(latencies)}{rate})"
    )
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=20)
    parser.add_argument("--requests", type=int, default=50, help="requests per client")
    parser.add_argument(
        "--interval-ms", type=float, default=200.0,
        help="paced run: each client sends one request every this many ms",
    )  # fmt: skip
    args = parser.parse_args()
    clients, requests, interval = args.clients, args.requests, args.interval_ms / 1e3

    design = get_preset("okken2021-prototype").replace(outer_radius_m=0.065)
    element_report(design)
    core = []
    for _ in range(200):
        start = time.perf_counter()
        element_report(design).to_dict()
        core.append(time.perf_counter() - start)

    with tempfile.TemporaryDirectory() as tmp:
        port = _free_port()
        proc = _start_server(Path(tmp), port)
        url = f"http://127.0.0.1:{port}"
        curve = ("POST", "/api/element/curve", BODY)
        try:
            print(f"magsea serve on {url}; {os.cpu_count()} CPUs, load average "
                  f"{os.getloadavg()[0]:.2f}; {clients} clients x {requests} requests")  # fmt: skip
            base = _summary("baseline: core element_report (in process)", core)
            lat, wall = asyncio.run(_load(url, *curve, 1, 200))
            single = _summary("baseline: element/curve, 1 client", lat, wall)
            lat, wall = asyncio.run(_load(url, "GET", "/api/health", None, clients, requests))
            floor = _summary(f"baseline: health, {clients} clients back to back", lat, wall)
            cpu0, client0 = _cpu_s(proc.pid), time.process_time()
            lat, wall = asyncio.run(_load(url, *curve, clients, requests))
            n = len(lat) + clients  # with the warm-up requests
            server_ms = (_cpu_s(proc.pid) - cpu0) / n * 1e3
            client_ms = (time.process_time() - client0) / n * 1e3
            saturated = _summary(f"element/curve, {clients} clients back to back", lat, wall)
            lat, wall = asyncio.run(_load(url, *curve, clients, requests, interval))
            paced = _summary(
                f"element/curve, {clients} clients, 1 per {args.interval_ms:g} ms", lat, wall
            )
        finally:
            proc.terminate()
            proc.wait(timeout=30)
    print(f"CPU per request: server {server_ms:.2f} ms, client {client_ms:.2f} ms; "
          f"load average now {os.getloadavg()[0]:.2f}")  # fmt: skip
    print()
    verdict = "met" if paced["p95"] <= TARGET_P95_MS else "NOT met"
    print(f"p95, {clients} paced clients: {paced['p95']:.2f} ms (target <= {TARGET_P95_MS:g} ms: "
          f"{verdict})")  # fmt: skip
    print(f"p95, {clients} clients back to back: {saturated['p95']:.2f} ms (bounded by CPU: "
          f"{clients} x {server_ms + client_ms:.1f} ms / {os.cpu_count()} CPUs)")  # fmt: skip
    print(f"ratio paced p50 / single-client p50: {paced['p50'] / single['p50']:.2f}")
    print(f"ratio back-to-back p95 / health p95 (same load): {saturated['p95'] / floor['p95']:.2f}")
    print(f"ratio single-client p50 / core p50: {single['p50'] / base['p50']:.2f}")
    print(f"median core time: {statistics.median(core) * 1e3:.3f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
