#!/usr/bin/env python3
"""Where the time goes under steady load (the tail-latency issue): one fflightd
and one `fflight bench` open loop on 127.0.0.1, with the server's state sampled
every 100 ms beside the bench's own per-second series.

    scripts/latency_probe.py [--load 0.8] [--duration 60] [--pin] [--build DIR] [--out DIR]

It measures the closed-loop capacity first (the same pinning), then holds the
open loop at --load of it. Every 100 ms it samples fflightd's /metrics (queue
depth, vertices pending, requests in flight, batches and their sizes, queue
and compute time), the CPU of both processes (/proc/PID/stat), the machine's
runnable threads (/proc/stat procs_running), and the bytes waiting in the
server's sockets (`ss`: receive queue = requests the server has not read yet,
send queue = answers the client has not read yet). --pin puts fflightd on CPU
0 and the bench on CPU 1 (taskset), so neither takes the other's core: a
diagnostic, not how it runs.

Writes OUT/samples.csv (the 100 ms timeline), OUT/bench.json (the bench's
report, --interval 1), and prints a table by second: the bench's jobs/s, p99
and max (from each job's due time), beside the
server's worst queue depth, mean batch, CPU of both, runnable threads and
socket queues in that second. Reading it: a high p99 with a low uncorrected
p99 and jobs sent late is the client falling behind its schedule; a deep
server queue with the server's CPU at its cores is the server's; bytes in the
receive queue with an idle server is the I/O threads not reading.
"""

import argparse
import csv
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import threading
import time
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HZ = os.sysconf("SC_CLK_TCK")
GAUGES = ["fflight_queue_depth", "fflight_pending_vertices", "fflight_requests_in_flight"]
COUNTERS = ["fflight_batch_size_count", "fflight_batch_size_sum", "fflight_compute_seconds_sum",
            "fflight_queue_seconds_sum", "fflight_queue_seconds_count", "fflight_jobs_total"]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cpu_seconds(pid):
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / HZ  # utime, stime (fields 14, 15)
    except (OSError, IndexError, ValueError):
        return None


def procs_running():
    with open("/proc/stat", encoding="ascii") as f:
        for line in f:
            if line.startswith("procs_running"):
                return int(line.split()[1])
    return None


def metrics(port):
    values = {}
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=2) as r:
        for line in r.read().decode().splitlines():
            if line.startswith("#"):
                continue
            m = re.match(r"^([a-z_]+)(?:\{[^}]*\})? ([0-9.eE+-]+)$", line)
            if m and m.group(1) in GAUGES + COUNTERS:
                values[m.group(1)] = values.get(m.group(1), 0.0) + float(m.group(2))
    return values


def socket_queues(port):
    """Bytes in the receive and send queues of the server's established sockets."""
    if not shutil.which("ss"):
        return None, None
    out = subprocess.run(["ss", "-tnH", "state", "established", f"( sport = :{port} )"],
                         capture_output=True, text=True).stdout
    recv = send = 0
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 2:
            recv += int(parts[0])
            send += int(parts[1])
    return recv, send


def pinned(cmd, cpu, pin):
    return (["taskset", "-c", str(cpu)] + cmd) if pin else cmd


def start_server(build, pin, metrics_port, log):
    out = open(log + ".out", "w+", encoding="utf-8")
    err = open(log, "w", encoding="utf-8")
    p = subprocess.Popen(pinned([os.path.join(build, "server", "fflightd"), "--listen", "127.0.0.1:0",
                                 "--metrics-listen", f"127.0.0.1:{metrics_port}"], 0, pin), stdout=out, stderr=err)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        out.seek(0)
        m = re.search(r"listening on (\S+)", out.read())
        if m:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{metrics_port}/readyz", timeout=2) as r:
                    if r.status == 200:
                        return p, m.group(1)
            except OSError:
                pass
        if p.poll() is not None:
            sys.exit(f"latency_probe: fflightd exited {p.returncode}; see {log}")
        time.sleep(0.2)
    p.kill()
    sys.exit("latency_probe: fflightd did not become ready")


def bench(build, address, pin, args, extra):
    cmd = pinned([os.path.join(build, "client", "fflight"), "bench", "--server", address, "--json",
                  "--vertices", str(args.vertices), "--lights", str(args.lights), "--encoding", "binary"] + extra,
                 1, pin)
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--load", type=float, default=0.8, help="the open loop's rate, a fraction of the capacity")
    ap.add_argument("--duration", type=float, default=60, help="seconds of open loop")
    ap.add_argument("--pin", action="store_true", help="fflightd on CPU 0, the bench on CPU 1")
    ap.add_argument("--vertices", type=int, default=1024)
    ap.add_argument("--lights", type=int, default=8)
    ap.add_argument("--connections", type=int, default=64)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "latency-probe"))
    args = ap.parse_args()
    if args.pin and (os.cpu_count() or 1) < 2:
        sys.exit("latency_probe: --pin needs two CPUs")
    os.makedirs(args.out, exist_ok=True)
    metrics_port = free_port()
    server, address = start_server(args.build, args.pin, metrics_port, os.path.join(args.out, "fflightd.log"))
    try:
        cap = bench(args.build, address, args.pin, args,
                    ["--concurrency", str(args.connections), "--duration", "5", "--warmup", "1"])
        capacity = float(json.loads(cap.communicate()[0])["jobs_per_s"])
        rate = max(1, round(capacity * args.load))
        print(f"latency_probe: capacity {capacity:,.0f} jobs/s{' (pinned)' if args.pin else ''}; open loop at "
              f"{rate:,} jobs/s ({args.load:.0%}) for {args.duration:g} s", file=sys.stderr)
        b = bench(args.build, address, args.pin, args,
                  ["--connections", str(args.connections), "--rate", str(rate), "--duration", str(args.duration),
                   "--warmup", "1", "--interval", "1", "--timeout", "30"])
        samples, stop = [], threading.Event()

        def sample():
            t0 = time.monotonic()
            while not stop.is_set():
                t = time.monotonic() - t0
                row = {"t": round(t, 3), "server_cpu_s": cpu_seconds(server.pid), "client_cpu_s": cpu_seconds(b.pid),
                       "runnable": procs_running()}
                try:
                    row.update(metrics(metrics_port))
                except OSError:
                    pass
                row["recv_q"], row["send_q"] = socket_queues(int(address.rsplit(":", 1)[1]))
                samples.append(row)
                stop.wait(max(0.0, 0.1 - (time.monotonic() - t0 - t)))

        sampler = threading.Thread(target=sample)
        sampler.start()
        report = json.loads(b.communicate()[0])
        stop.set()
        sampler.join()
    finally:
        server.terminate()
        server.wait()
    with open(os.path.join(args.out, "bench.json"), "w", encoding="utf-8") as f:
        json.dump(report, f, indent=1)
    keys = ["t", "server_cpu_s", "client_cpu_s", "runnable", "recv_q", "send_q"] + GAUGES + COUNTERS
    with open(os.path.join(args.out, "samples.csv"), "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(samples)
    summarize(report, samples, args)


def summarize(report, samples, args):
    lat = report["latency_ms"]
    unc = report.get("latency_uncorrected_ms", {})
    sl = report.get("send_lateness", {})
    print(f"open loop {float(report['rate']):,.0f} jobs/s offered, {float(report['jobs_per_s']):,.0f} answered; "
          f"p50 {lat['p50']:.2f} ms, p99 {lat['p99']:.2f} ms, max {lat['max']:.2f} ms; uncorrected p99 "
          f"{unc.get('p99', float('nan')):.2f} ms; sent late {sl.get('sent_late', 0):,} (p99 {sl.get('p99_ms', 0):.1f} ms)"
          f"; client {float(report['client_cpu_cores']):.2f} cores{'; pinned' if args.pin else ''}")
    intervals = report.get("intervals") or []
    if not intervals or not samples:
        return
    # The bench's seconds run from its start after the warm-up; the samples from the bench's
    # launch: align on the end (both stop with the run's last answer, give or take the drain).
    offset = samples[-1]["t"] - sum(float(i.get("seconds", 1)) for i in intervals)
    print(" s  | jobs/s | p99 ms | max ms | queue max | batch | srv cores | cli cores | runnable | recv-q KB | send-q KB")
    start = offset
    for i, iv in enumerate(intervals):
        end = start + float(iv.get("seconds", 1))
        win = [s for s in samples if start <= s["t"] < end]
        start = end
        if len(win) < 2:
            continue

        def delta(k):
            a, z = win[0].get(k), win[-1].get(k)
            return (z - a) if a is not None and z is not None else None

        span = win[-1]["t"] - win[0]["t"] or 1
        batches = delta("fflight_batch_size_count")
        mean_batch = (delta("fflight_batch_size_sum") / batches) if batches else 0
        srv = (delta("server_cpu_s") or 0) / span
        cli = (delta("client_cpu_s") or 0) / span
        qmax = max(s.get("fflight_queue_depth", 0) for s in win)
        run = max(s.get("runnable") or 0 for s in win)
        rq = max((s.get("recv_q") or 0) for s in win) / 1024
        sq = max((s.get("send_q") or 0) for s in win) / 1024
        print(f"{i + 1:3d} | {float(iv.get('jobs_per_s', 0)):6.0f} | {float(iv.get('p99_ms', 0)):6.1f} | "
              f"{float(iv.get('max_ms', 0)):6.1f} | {qmax:9.0f} | {mean_batch:5.1f} | "
              f"{srv:9.2f} | {cli:9.2f} | {run:8d} | {rq:9.0f} | {sq:9.0f}")


if __name__ == "__main__":
    main()
