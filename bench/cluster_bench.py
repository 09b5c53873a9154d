#!/usr/bin/env python3
"""Facet replicas on one PostgreSQL: jobs per second for small jobs with 1, 2 and 3 replicas,
and the queue's claim latency (a job's started_at minus its created_at, one job at a time).

    python3 bench/cluster_bench.py [--jobs 600] [--clients 8] [--build build]

Starts its own PostgreSQL (scripts/pg-test-cluster, port 25440) and `facet serve --store
postgres` replicas on loopback; the clients submit round robin to the replicas directly (no
balancer in the way) and the run ends when the database has every job finished. Only the
standard library; psql reads the timestamps.
"""
import argparse
import json
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from datetime import datetime

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PG_PORT = 25440  # below the ephemeral port range


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def psql(url, sql):
    out = subprocess.run(["psql", "-qtA", url, "-c", sql], check=True, capture_output=True, text=True).stdout
    return [line.split("|") for line in out.strip().splitlines() if line]


def request(port, method, path, body=None, ctype="application/json"):
    req = urllib.request.Request(f"http://127.0.0.1:{port}{path}", data=body, method=method)
    if body is not None:
        req.add_header("Content-Type", ctype)
    with urllib.request.urlopen(req, timeout=60) as r:
        return json.loads(r.read() or b"null")


def wait_healthy(port, proc, seconds=30):
    deadline = time.time() + seconds
    while time.time() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"replica on {port} exited")
        try:
            if request(port, "GET", "/healthz")["status"] == "ok":
                return
        except OSError:
            pass
        time.sleep(0.05)
    raise RuntimeError(f"replica on {port} did not start")


def iso(s):
    return datetime.fromisoformat(s.replace("Z", "+00:00"))


def run(args, work, replicas):
    db = f"bench{replicas}"
    admin = f"host=127.0.0.1 port={PG_PORT} user=facet dbname=postgres"
    psql(admin, f"DROP DATABASE IF EXISTS {db} WITH (FORCE)")
    psql(admin, f"CREATE DATABASE {db}")
    url = f"host=127.0.0.1 port={PG_PORT} user=facet dbname={db}"
    procs, ports = [], []
    exe = os.path.join(ROOT, args.build, "facet")
    for i in range(replicas):
        port = free_port()
        data = os.path.join(work, f"{db}-r{i}")
        procs.append(subprocess.Popen([exe, "serve", "--port", str(port), "--data", data, "--workers", str(args.workers),
                                       "--store", "postgres", "--database-url", url, "--replica-id", f"r{i}",
                                       "--quiet-log", "--grace", "0"], stderr=subprocess.DEVNULL))
        ports.append(port)
    try:
        for p, proc in zip(ports, procs):
            wait_healthy(p, proc)
        with open(os.path.join(ROOT, "tests/data/TinyTorus.obj"), "rb") as f:
            mesh = request(ports[0], "POST", "/v1/meshes?format=obj", f.read(), "application/octet-stream")["id"]
        job = json.dumps({"type": "analyze", "input": {"mesh": mesh}}).encode()

        # Claim latency: one job at a time, each waited for.
        for k in range(args.latency_jobs):
            request(ports[k % replicas], "POST", "/v1/jobs?wait=30", job)
        rows = psql(url, "SELECT created_at, started_at FROM jobs ORDER BY seq")
        latency = sorted((iso(s) - iso(c)).total_seconds() * 1000 for c, s in rows)

        # Throughput: `clients` threads submit round robin; done when every job has ended.
        before = len(rows)
        t0 = time.perf_counter()
        errors = []

        def client(t):
            try:
                for i in range(t, args.jobs, args.clients):
                    request(ports[i % replicas], "POST", "/v1/jobs", job)
            except Exception as e:  # noqa: BLE001 - reported below
                errors.append(repr(e))

        threads = [threading.Thread(target=client, args=(t,)) for t in range(args.clients)]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        if errors:
            raise RuntimeError(errors[0])
        while True:
            done = int(psql(url, "SELECT COUNT(*) FROM jobs WHERE status IN ('succeeded', 'failed', 'cancelled')")[0][0])
            if done >= before + args.jobs:
                break
            time.sleep(0.02)
        seconds = time.perf_counter() - t0
        owners = psql(url, f"SELECT owner, COUNT(*) FROM jobs GROUP BY owner ORDER BY owner")
        failed = int(psql(url, "SELECT COUNT(*) FROM jobs WHERE status <> 'succeeded'")[0][0])
        return {
            "replicas": replicas,
            "jobs_per_s": args.jobs / seconds,
            "seconds": seconds,
            "failed": failed,
            "claim_ms_median": statistics.median(latency),
            "claim_ms_p95": latency[int(0.95 * (len(latency) - 1))],
            "per_replica": {o: int(n) for o, n in owners},
        }
    finally:
        for proc in procs:
            proc.terminate()
        for proc in procs:
            proc.wait()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=600)
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2, help="workers per replica")
    ap.add_argument("--latency-jobs", type=int, default=50)
    ap.add_argument("--build", default="build")
    args = ap.parse_args()
    work = tempfile.mkdtemp(prefix="facet-cluster-bench-")
    os.chmod(work, 0o755)  # the server runs as user postgres when we are root
    pg = os.path.join(work, "pg")
    script = os.path.join(ROOT, "scripts/pg-test-cluster")
    subprocess.run([script, "start", pg, str(PG_PORT)], check=True)
    try:
        results = [run(args, work, n) for n in (1, 2, 3)]
    finally:
        subprocess.run([script, "stop", pg], check=False)
        shutil.rmtree(work, ignore_errors=True)
    base = results[0]["jobs_per_s"]
    print(f"{args.jobs} analyze jobs of TinyTorus.obj from {args.clients} clients, {args.workers} workers per replica;"
          f" claim latency over {args.latency_jobs} jobs one at a time")
    print("| replicas | jobs/s | vs 1 replica | failed | claim latency median (ms) | p95 (ms) | jobs per replica |")
    print("|---|---|---|---|---|---|---|")
    for r in results:
        share = ", ".join(f"{k}: {v}" for k, v in r["per_replica"].items())
        print(f"| {r['replicas']} | {r['jobs_per_s']:.0f} | {r['jobs_per_s'] / base:.2f} | {r['failed']} |"
              f" {r['claim_ms_median']:.1f} | {r['claim_ms_p95']:.1f} | {share} |")


if __name__ == "__main__":
    sys.exit(main())
