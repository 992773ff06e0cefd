#!/usr/bin/env python3
"""Formats the benchmark results of scripts/bench.sh into docs/PERFORMANCE.md.

Reads PERF_DIR/*.json: Google Benchmark's --benchmark_out JSON of
fflight_bench (recognized by its "context" and "benchmarks"; the machine
limits are in its context) and the reports of `fflight bench --json`
(e2e_*.json: the end-to-end rows; small_*.json: the small-jobs target;
curve_*.json: the load-latency curve) with bench.sh's NAME.server beside
each (the server's CPU).
Rewrites only what lies between <!-- generated:begin --> and
<!-- generated:end --> in the document, and draws the plots with gnuplot
(scripts and data are left in PERF_DIR/performance.gp and latency-load.gp).

Standard library only.
"""

import argparse
import datetime
import glob
import json
import os
import re
import shutil
import statistics
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import perf_sections  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BEGIN = "<!-- generated:begin -->"
END = "<!-- generated:end -->"

# The rows of the table, in order: (key, label).
PATHS = [
    ("BM_reference", "reference, 1 thread"),
    ("BM_kernel_resident", "kernel, buffers resident"),
    ("BM_kernel_copy", "kernel, with host copies"),
    ("BM_engine_run", "engine.run (zero-copy)"),
    ("BM_kernel_coherent", "kernel, resident, coherent mesh"),
    ("BM_scalar", "plain scalar loop, 1 thread"),
    ("BM_mesa", "Mesa llvmpipe (feedback, glDrawArrays)"),
    ("e2e_json", "end to end, JSON"),
    ("e2e_binary", "end to end, binary"),
]
LIGHTS = [1, 8, 64]
DEFAULT_FLOPS_PER_VERTEX_LIGHT = 94.0  # bench/bench_lighting.cpp's FLOPS_PER_VERTEX_LIGHT
DEFAULT_BYTES_PER_VERTEX = 40.0        # 24 in + 16 out

# The targets.
TARGET_KERNEL_VL = 1e9         # kernel 1M x 8: vertex-lights/s
TARGET_BINARY_V = 40e6         # binary end to end 1M x 8: vertices/s
TARGET_JSON_V = 5e6            # JSON end to end 1M x 8: vertices/s
TARGET_SMALL_JOBS = 10000.0    # 1k x 8, 64 clients, binary: jobs/s
TARGET_SMALL_P99_MS = 5.0      # ... with p99 below

# Issue 19's targets: ratios within one run.
TARGET_VL_PER_GFLOPS = 5e6     # kernel 1M x 8: vertex-lights/s per GFLOP/s of the probe's FMA peak
TARGET_KERNEL_OVER_MESA = 12.0  # kernel 1M x 8 / Mesa's llvmpipe 1M x 8, vertex-lights/s
TARGET_COHERENT_OVER_SCENE = 1.5  # kernel on the coherent 1M mesh / on the benchmark scene
TARGET_BINARY_OVER_SCALAR = 12.0  # binary end to end 1M x 8 / the plain scalar loop 1M x 8
TARGET_JSON_OVER_SCALAR = 1.5     # JSON end to end 1M x 8 / the plain scalar loop 1M x 8


def size_label(v):
    if v >= 1 << 20 and v % (1 << 20) == 0:
        return f"{v >> 20}M"
    if v >= 1024 and v % 1024 == 0:
        return f"{v >> 10}k"
    return str(v)


def load(perf_dir):
    """Returns (gbench documents, e2e reports by (path, vertices, lights), small-jobs reports,
    load-latency curve reports, mixed-load and overload reports)."""
    gbench, e2e, small, curve, mixed = [], {}, [], [], []
    for path in sorted(glob.glob(os.path.join(perf_dir, "*.json"))):
        try:
            with open(path, encoding="utf-8") as f:
                doc = json.load(f)
        except (OSError, json.JSONDecodeError) as e:
            print(f"perf_report: skipping {path}: {e}", file=sys.stderr)
            continue
        name = os.path.basename(path)
        if isinstance(doc, dict) and "benchmarks" in doc and "context" in doc:
            gbench.append(doc)
        elif isinstance(doc, dict) and "vertices_per_s" in doc and "encoding" in doc:
            doc["_file"] = name
            server = path[: -len(".json")] + ".server"  # bench.sh's measure of the server's CPU
            if os.path.exists(server):
                try:
                    with open(server, encoding="utf-8") as f:
                        doc["server_cpu_cores"] = float(json.load(f)["server_cpu_cores"])
                except (OSError, ValueError, KeyError) as e:
                    print(f"perf_report: {server}: {e}", file=sys.stderr)
            if name.startswith("curve_"):
                curve.append(doc)
            elif perf_sections.is_section(name):
                mixed.append(doc)
            elif name.startswith("small_"):
                small.append(doc)
            else:
                e2e[("e2e_" + doc["encoding"], int(doc["vertices"]), int(doc["lights"]))] = doc
        elif isinstance(doc, dict) and "fma_gflops" in doc:
            pass  # a fflight_probe --json report: the limits come from the benchmark's own context
        else:
            print(f"perf_report: {name}: not a benchmark report, skipped", file=sys.stderr)
    return gbench, e2e, small, curve, mixed


NAME = re.compile(r"^(BM_\w+)/(\d+)/(\d+)(/|$)")


def gbench_results(docs):
    """{(path, vertices, lights): {"v": vertices/s, "vl": vertex-lights/s, ...}} from the
    Google Benchmark documents (the median when there are repetitions)."""
    runs, medians, errors = {}, {}, {}
    for doc in docs:
        for b in doc["benchmarks"]:
            m = NAME.match(b.get("run_name", b.get("name", "")))
            if not m:
                continue
            key = (m.group(1), int(m.group(2)), int(m.group(3)))
            if b.get("error_occurred"):
                errors[key] = b.get("error_message", "error")
                continue
            if "vertices_per_s" not in b:
                continue
            entry = {"v": float(b["vertices_per_s"]), "vl": float(b["vertex_lights_per_s"])}
            for k in ("gflops_fraction", "bytes_fraction", "bytes_per_s"):
                if k in b:
                    entry[k] = float(b[k])
            if b.get("run_type") == "aggregate":
                if b.get("aggregate_name") == "median":
                    medians[key] = entry
            else:
                runs.setdefault(key, []).append(entry)
    out = {}
    for key, entries in runs.items():
        out[key] = {k: statistics.median(e[k] for e in entries if k in e) for k in entries[0]}
    out.update(medians)
    return out, errors


def limits_of(docs):
    for doc in docs:
        c = doc.get("context", {})
        if "machine_fma_gflops" in c:
            return {
                "fma_gflops": float(c["machine_fma_gflops"]),
                "memory_gbs": float(c["machine_memory_gbs"]),
                "isa": c.get("machine_fma_isa", "?"),
                "threads": c.get("machine_probe_threads", "2"),
                "flops": float(c.get("flops_per_vertex_light", DEFAULT_FLOPS_PER_VERTEX_LIGHT)),
                "bytes": float(c.get("bytes_per_vertex", DEFAULT_BYTES_PER_VERTEX)),
                "context": c,
            }
    return None


def fmt_rate(v, vl):
    return f"{v / 1e6:.3g} ({vl / 1e9:.3g})"


def table_head(columns):
    """The header and rule of a table with a column per (vertices, lights)."""
    return ["| path | " + " | ".join(f"{size_label(v)}×{l}" for v, l in columns) + " |",
            "|---|" + "---:|" * len(columns)]


def pct(x):
    if x >= 0.1:
        return f"{100 * x:.0f}%"
    if x >= 0.001:
        return f"{100 * x:.2g}%"
    return f"{100 * x:.1g}%"


def build(perf_dir, doc_path, png_path, mode):
    gdocs, e2e, small, curve, mixed = load(perf_dir)
    results, errors = gbench_results(gdocs)
    limits = limits_of(gdocs)
    rows = dict(results)
    for key, r in e2e.items():
        if int(r.get("jobs", 0)) == 0:
            errors[key] = "no job sent in the window was answered"  # each took longer than the run
            continue
        rows[key] = {"v": float(r["vertices_per_s"]), "vl": float(r["vertex_lights_per_s"])}

    sizes = sorted({k[1] for k in rows} | {k[1] for k in errors})
    columns = [(v, l) for v in sizes for l in LIGHTS if any((p, v, l) in rows for p, _ in PATHS)]
    lines = []
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines.append(f"_Generated by `scripts/perf_report.py` from `{os.path.relpath(os.path.abspath(perf_dir), ROOT)}/` on {now}"
                 f"{' — a QUICK smoke run (tiny sizes, short runs): not a measurement' if mode == 'quick' else ''}"
                 f"{' — some sections only (BENCH_ONLY)' if mode == 'partial' else ''}._")
    lines.append("")

    # -- the machine
    lines.append("### The machine's limits, measured in the same run")
    lines.append("")
    if limits:
        c = limits["context"]
        fl, by = limits["flops"], limits["bytes"]
        lines.append(f"- **peak FMA: {limits['fma_gflops']:.1f} GFLOP/s** ({limits['threads']} threads, "
                     f"{limits['isa']}, an FMA counted as 2 flops per lane; best of 3)")
        lines.append(f"- **memory bandwidth: {limits['memory_gbs']:.1f} GB/s** ({limits['threads']} threads, "
                     f"triad a = b + s·c over 3 × 256 MiB, 24 bytes per element, write-allocate not counted; best of 3)")
        lines.append(f"- host: {c.get('host_name', '?')}, {c.get('num_cpus', '?')} CPUs at "
                     f"{c.get('mhz_per_cpu', '?')} MHz (as the OS reports), load average at start "
                     f"{', '.join(f'{x:.2f}' for x in c.get('load_avg', [])) or '?'}; {c.get('date', '')}")
        lines.append(f"- counted work: {fl:.0f} flops per vertex-light (lighting.cl's per-light code for the "
                     f"benchmark scene; see `FLOPS_PER_VERTEX_LIGHT` in bench/bench_lighting.cpp), "
                     f"{by:.0f} bytes per vertex (24 in, 16 out)")
        ceil_lines = []
        for l in LIGHTS:
            compute = limits["fma_gflops"] * 1e9 / (fl * l)
            memory = limits["memory_gbs"] * 1e9 / by
            ceil_lines.append(f"{l} light{'s' if l > 1 else ''}: {min(compute, memory) / 1e6:.0f} M vertices/s "
                              f"({'memory' if memory < compute else 'compute'}-bound)")
        lines.append("- so the ceilings: " + "; ".join(ceil_lines))
    else:
        lines.append("_No fflight_bench results (kernels.json) were found: no limits._")
    lines.append("")

    # -- throughput
    lines.append("### Throughput: M vertices/s (G vertex-lights/s)")
    lines.append("")
    lines.append("Benchmark scene (`fflight::benchmark_job`): N vertices × L positional, attenuated, specular "
                 "spotlights; columns are vertices × lights.")
    lines.append("")
    if columns:
        lines.extend(table_head(columns))
        for p, label in PATHS:
            cells = []
            for v, l in columns:
                r = rows.get((p, v, l))
                if r:
                    cells.append(fmt_rate(r["v"], r["vl"]))
                elif (p, v, l) in errors:
                    cells.append("none answered" if errors[(p, v, l)].startswith("no job") else "error")
                else:
                    cells.append("—")
            if any(c != "—" for c in cells):
                lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
        lines.append("— : not run (the reference skips vertices × lights > 32 M, which would take over ~3 s "
                     "an iteration; end to end runs 8 lights, and 1 and 64 at 1M). End-to-end rows: closed loop, "
                     "concurrency 64 at 1k vertices and 2 above, client and server on this machine.")
        lines.append("")

        # -- fractions
        if limits:
            lines.append("### Fraction of the machine's limits: FMA peak · memory bandwidth")
            lines.append("")
            lines.append(f"Each cell: vertex-lights/s × {limits['flops']:.0f} flops ÷ peak FMA, and vertices/s × "
                         f"{limits['bytes']:.0f} bytes ÷ triad bandwidth. For the reference (which computes in "
                         "double, differently) and the end-to-end rows it is the same useful work, not the "
                         "instructions they run.")
            lines.append("")
            lines.extend(table_head(columns))
            for p, label in PATHS:
                cells = []
                for v, l in columns:
                    r = rows.get((p, v, l))
                    if not r:
                        cells.append("—")
                        continue
                    f = r["vl"] * limits["flops"] / (limits["fma_gflops"] * 1e9)
                    b = r["v"] * limits["bytes"] / (limits["memory_gbs"] * 1e9)
                    cells.append(f"{pct(f)} · {pct(b)}")
                if any(c != "—" for c in cells):
                    lines.append(f"| {label} | " + " | ".join(cells) + " |")
            lines.append("")

    # -- the JSON codec
    codec = [("BM_json_decode_request", "server: parse a job (json_bulk for the arrays, simdjson for the rest)"),
             ("BM_json_encode_response", "server: write the colors (std::to_chars, lane repeats copied)"),
             ("BM_json_encode_request", "client: write a job"),
             ("BM_json_decode_response", "client: parse the colors (json_bulk)")]
    codec_sizes = sorted({k[1] for k in rows if k[0] in dict(codec)})
    if codec_sizes:
        lines.append("### The JSON codec, one thread: MB/s of JSON text (M vertices/s)")
        lines.append("")
        per_vertex = {p_: r["bytes_per_s"] / r["v"] for (p_, v, l), r in rows.items()
                      if p_ in dict(codec) and "bytes_per_s" in r and r["v"] > 0}
        job_b = per_vertex.get("BM_json_decode_request", 0)
        resp_b = per_vertex.get("BM_json_encode_response", 0)
        lines.append(f"What the JSON rows above spend their CPU on (`BM_json_*` in fflight_bench); the text of a "
                     f"job is {job_b:.0f} bytes a vertex, a response's {resp_b:.0f} (float32 colors).")
        lines.append("")
        lines.append("| step | " + " | ".join(f"{size_label(v)}×8" for v in codec_sizes) + " |")
        lines.append("|---|" + "---:|" * len(codec_sizes))
        for p_, label in codec:
            cells = []
            for v in codec_sizes:
                r = rows.get((p_, v, 8))
                cells.append(f"{r['bytes_per_s'] / 1e6:.0f} ({r['v'] / 1e6:.2f})" if r and "bytes_per_s" in r else "—")
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")

    # -- issue 19's targets: ratios in one run
    lines.extend(ratio_targets(rows, limits, perf_dir, mode))

    # -- targets
    lines.append("### The issue's targets")
    lines.append("")
    lines.append("| target | measured | |")
    lines.append("|---|---|---|")

    def verdict(ok):
        return "**PASS**" if ok else "**FAIL**"

    M = 1 << 20
    r = rows.get(("BM_kernel_resident", M, 8))
    lines.append("| kernel (resident) 1M × 8 ≥ 1 G vertex-lights/s | "
                 + (f"{r['vl'] / 1e9:.2f} G vertex-lights/s | {verdict(r['vl'] >= TARGET_KERNEL_VL)} |" if r
                    else "not measured | — |"))
    r = rows.get(("e2e_binary", M, 8))
    lines.append("| binary end to end 1M × 8 ≥ 40 M vertices/s | "
                 + (f"{r['v'] / 1e6:.1f} M vertices/s | {verdict(r['v'] >= TARGET_BINARY_V)} |" if r
                    else "not measured | — |"))
    r = rows.get(("e2e_json", M, 8))
    lines.append("| JSON end to end 1M × 8 ≥ 5 M vertices/s | "
                 + (f"{r['v'] / 1e6:.2f} M vertices/s | {verdict(r['v'] >= TARGET_JSON_V)} |" if r
                    else "not measured | — |"))
    def small_run(mode):
        return next((x for x in small if int(x["vertices"]) == 1024 and int(x["lights"]) == 8
                     and x["encoding"] == "binary" and x.get("mode", "closed") == mode), None)

    def small_figures(x):
        errs = sum(x.get("errors", {}).values())
        return (f"{float(x['jobs_per_s']):,.0f} jobs/s, p99 {float(x['latency_ms']['p99']):.2f} ms "
                f"(p50 {float(x['latency_ms']['p50']):.2f} ms), bench client using "
                f"{float(x['client_cpu_cores']):.2f} cores{f', {errs} errors' if errs else ''}")

    closed, opened = small_run("closed"), small_run("open")
    if closed or opened:
        # Met when the server answers the target rate with the target p99: open loop
        # at 10,000 jobs/s (latency from each job's due time), or a closed loop
        # that does both at once.
        parts, met = [], False
        if closed:
            parts.append(f"closed loop, {closed['connections']} connections: {small_figures(closed)}")
            met |= (float(closed["jobs_per_s"]) >= TARGET_SMALL_JOBS
                    and float(closed["latency_ms"]["p99"]) < TARGET_SMALL_P99_MS)
        if opened:
            parts.append(f"open loop at {float(opened['rate']):,.0f} jobs/s over {opened['connections']} "
                         f"connections: {small_figures(opened)}")
            met |= (float(opened["rate"]) >= TARGET_SMALL_JOBS
                    and float(opened["jobs_per_s"]) >= 0.99 * TARGET_SMALL_JOBS
                    and float(opened["latency_ms"]["p99"]) < TARGET_SMALL_P99_MS
                    and not sum(opened.get("errors", {}).values()))
        lines.append("| small jobs 1k × 8, 64 clients, binary: ≥ 10,000 jobs/s with p99 < 5 ms | "
                     + "; ".join(parts) + f" | {verdict(met)} |")
    else:
        lines.append("| small jobs 1k × 8, 64 clients, binary: ≥ 10,000 jobs/s with p99 < 5 ms | not measured | — |")
    lines.extend(curve_targets(curve))
    lines.extend(perf_sections.targets(mixed, small))
    lines.append("")
    lines.append("The end-to-end figures include the load generator: `fflight bench` runs on the same 2 cores as "
                 "fflightd (its own CPU use is in the table below).")
    lines.append("")

    # -- the load-latency curve
    lines.extend(curve_section(curve, doc_path, png_path, perf_dir))

    # -- mixed load and overload
    lines.extend(perf_sections.section(mixed))

    # -- end-to-end details
    runs = sorted(list(e2e.values()) + small, key=lambda x: (x["_file"].startswith("small_"), x["encoding"],
                                                             int(x["vertices"]), int(x["lights"])))
    if runs:
        lines.append("### End-to-end runs (`fflight bench --json`)")
        lines.append("")
        lines.append("| report | encoding | vertices × lights | connections | s | jobs/s | M vertices/s | p50 ms | "
                     "p99 ms | MB/s out · in | server queue · compute µs | mean batch | client cores | errors |")
        lines.append("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for x in runs:
            lat = x["latency_ms"]
            errs = sum(x.get("errors", {}).values())
            lines.append(
                f"| {x['_file']} | {x['encoding']} | {size_label(int(x['vertices']))} × {x['lights']} | "
                f"{x['connections']} | {float(x['seconds']):.1f} | {float(x['jobs_per_s']):,.1f} | "
                f"{float(x['vertices_per_s']) / 1e6:.2f} | {float(lat['p50']):.2f} | {float(lat['p99']):.2f} | "
                f"{float(x['mb_per_s_out']):.0f} · {float(x['mb_per_s_in']):.0f} | "
                f"{float(x['server_mean_queue_us']):.0f} · {float(x['server_mean_compute_us']):.0f} | "
                f"{float(x['server_mean_batch']):.1f} | {float(x['client_cpu_cores']):.2f} | {errs} |")
        lines.append("")

    # -- the plot
    plotted = plot(rows, limits, perf_dir, png_path)
    if plotted:
        rel = os.path.relpath(png_path, os.path.dirname(os.path.abspath(doc_path)))
        lines.append(f"![Throughput against mesh size, 8 lights]({rel})")
        lines.append("")
        lines.append("Throughput in vertices/s against mesh size, log-log, 8 lights, one line per path; the "
                     "dashed lines are the ceilings the measured limits put at 8 lights.")
        lines.append("")

    # -- the commands
    commands = os.path.join(perf_dir, "commands.txt")
    if os.path.exists(commands):
        with open(commands, encoding="utf-8") as f:
            cmds = [c.rstrip("\n") for c in f if c.strip()]
        lines.append("### The commands that produced these figures (as `scripts/bench.sh` ran them)")
        lines.append("")
        lines.append("```sh")
        lines.extend(cmds)
        lines.append("```")
        lines.append("")

    write_doc(doc_path, "\n".join(lines))


def ratio_targets(rows, limits, perf_dir, mode):
    """Issue 19's targets, each a ratio of two figures measured in this run (at 1M x 8; 64k x 8 in a
    quick run)."""
    V = 65536 if mode == "quick" else 1 << 20
    n = size_label(V)
    cpu = ""
    try:
        with open(os.path.join(perf_dir, "cpu.txt"), encoding="utf-8") as f:
            cpu = f.read().strip()
    except OSError:
        pass
    lines = ["### Issue 19's targets: ratios measured in the same run", ""]
    lines.append(f"Each target is the ratio of two figures from this run{f' on {cpu}' if cpu else ''}; "
                 f"{n} vertices × 8 lights. Kernel rows: `fflight_bench`, buffers resident; Mesa: the faster of "
                 "`BM_mesa` (glDrawArrays) and `BM_mesa_immediate` (glBegin/glEnd), feedback mode; end to end: "
                 "`fflight bench`, closed loop, 2 connections.")
    lines.append("")
    lines.append("| target | ratio | | figures |")
    lines.append("|---|---:|---|---|")

    def vl(key):
        r = rows.get((key, V, 8))
        return r["vl"] if r else None

    def G(x):
        return f"{x / 1e9:.3g} G" if x >= 1e9 else f"{x / 1e6:.3g} M"

    def row(label, ratio, target, figures):
        if ratio is None:
            lines.append(f"| {label} | not measured | — | {figures} |")
        else:
            shown = f"{ratio / 1e6:.3g} M" if "GFLOP" in label else f"{ratio:.3g}×"
            lines.append(f"| {label} | {shown} | "
                         f"{'**PASS**' if ratio >= target else '**FAIL**'} | {figures} |")

    kernel = vl("BM_kernel_resident")
    peak = limits["fma_gflops"] if limits else None
    row(f"kernel alone, benchmark scene: ≥ {TARGET_VL_PER_GFLOPS / 1e6:g} M vertex-lights/s per GFLOP/s of peak",
        kernel / peak if kernel and peak else None, TARGET_VL_PER_GFLOPS,
        (f"{G(kernel) if kernel else '—'} vertex-lights/s ÷ {f'{peak:.1f}' if peak else '—'} GFLOP/s probe peak"
         + (f" = {kernel / peak / 1e6:.3g} M per GFLOP/s" if kernel and peak else "")))
    mesa_rows = [(vl(k), k) for k in ("BM_mesa", "BM_mesa_immediate") if vl(k)]
    mesa, mesa_key = max(mesa_rows) if mesa_rows else (None, None)
    row(f"kernel alone, benchmark scene: ≥ {TARGET_KERNEL_OVER_MESA:g}× Mesa's llvmpipe",
        kernel / mesa if kernel and mesa else None, TARGET_KERNEL_OVER_MESA,
        f"{G(kernel) if kernel else '—'} ÷ {G(mesa) if mesa else '—'} vertex-lights/s"
        + (f" (`{mesa_key}`)" if mesa_key else ""))
    coherent = vl("BM_kernel_coherent")
    row(f"kernel alone, coherent mesh ÷ benchmark scene: ≥ {TARGET_COHERENT_OVER_SCENE:g}×",
        coherent / kernel if coherent and kernel else None, TARGET_COHERENT_OVER_SCENE,
        f"{G(coherent) if coherent else '—'} ÷ {G(kernel) if kernel else '—'} vertex-lights/s")
    scalar = vl("BM_scalar")
    binary, json_ = vl("e2e_binary"), vl("e2e_json")
    row(f"end to end, binary ÷ the plain scalar loop: ≥ {TARGET_BINARY_OVER_SCALAR:g}×",
        binary / scalar if binary and scalar else None, TARGET_BINARY_OVER_SCALAR,
        f"{G(binary) if binary else '—'} ÷ {G(scalar) if scalar else '—'} vertex-lights/s")
    row(f"end to end, JSON ÷ the plain scalar loop: ≥ {TARGET_JSON_OVER_SCALAR:g}×",
        json_ / scalar if json_ and scalar else None, TARGET_JSON_OVER_SCALAR,
        f"{G(json_) if json_ else '—'} ÷ {G(scalar) if scalar else '—'} vertex-lights/s")
    lines.append("")
    # The figures beside them, without a target.
    info = []
    demo = [(v, r) for (p, v, l), r in rows.items() if p == "BM_kernel_demo" and l == 8]
    for v, r in demo:
        info.append(f"the kernel on the client's demo mesh ({v:,} vertices, its own order) × 8: {G(r['vl'])} "
                    "vertex-lights/s" + (f", {r['vl'] / kernel:.3g}× the benchmark scene's at {n}" if kernel else ""))
    er, ec = vl("BM_engine_run"), vl("BM_engine_run_coherent")
    if er and ec:
        info.append(f"engine.run, coherent ÷ benchmark scene: {G(ec)} ÷ {G(er)} = {ec / er:.3g}×")
    if kernel and scalar:
        info.append(f"kernel alone ÷ the plain scalar loop: {kernel / scalar:.3g}×")
    if mesa and scalar:
        info.append(f"Mesa ÷ the plain scalar loop: {mesa / scalar:.3g}×")
    if info:
        lines.append("Beside them (no target): " + "; ".join(info) + ".")
        lines.append("")
    return lines


def curve_points(curve):
    """[(percent of capacity, report)] of the load-latency curve, by load."""
    points = []
    for x in curve:
        m = re.search(r"_p(\d+)\.json$", x["_file"])
        if m and int(x.get("jobs", 0)) > 0:
            points.append((int(m.group(1)), x))
    return sorted(points, key=lambda p: p[0])


# The load-latency targets (the tail-latency issue): ratios within one run, to
# the p50 at 25% of the closed-loop capacity. bench.sh holds each load for
# BENCH_CURVE_DURATION seconds; the 80% target's "for at least 4 minutes" is
# scripts/soak.sh's (its verdict applies the same ratio).
CURVE_TARGETS = [(50, 4.0), (80, 10.0)]


def curve_targets(curve):
    points = dict(curve_points(curve))
    base = points.get(25)
    rows = []
    for pct_, ratio in CURVE_TARGETS:
        label = f"open loop at {pct_}% of capacity: p99 ≤ {ratio:g}× the p50 at 25%"
        x = points.get(pct_)
        if not base or not x:
            rows.append(f"| {label} | not measured | — |")
            continue
        p50 = float(base["latency_ms"]["p50"])
        p99 = float(x["latency_ms"]["p99"])
        errs = sum(x.get("errors", {}).values())
        ok = p50 > 0 and p99 <= ratio * p50 and not errs
        rows.append(f"| {label} | p99 {p99:.2f} ms = {p99 / p50 if p50 > 0 else float('inf'):.1f}× "
                    f"(p50 at 25%: {p50:.2f} ms), {float(x['seconds']):.0f} s"
                    f"{f', {errs} errors' if errs else ''} | {'**PASS**' if ok else '**FAIL**'} |")
    return rows


def curve_section(curve, doc_path, png_path, perf_dir):
    points = curve_points(curve)
    if not points:
        return []
    lines = ["### Latency against offered load (small jobs, open loop)", ""]
    first = points[0][1]
    capacity = float(first["rate"]) * 100 / points[0][0]
    lines.append(f"1k vertices × 8 lights, binary, {first['connections']} connections; the offered rate a fraction "
                 f"of the closed loop's capacity measured just before ({capacity:,.0f} jobs/s); latency from each "
                 "job's due time (corrected for coordinated omission). CPU: cores used by the bench client "
                 "and by fflightd, which share the machine.")
    lines.append("")
    lines.append("| load | offered jobs/s | answered jobs/s | p50 ms | p99 ms | p99.9 ms | max ms | sent late | "
                 "client cores | server cores | errors |")
    lines.append("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for pct_, x in points:
        lat = x["latency_ms"]
        errs = sum(x.get("errors", {}).values())
        server = x.get("server_cpu_cores")
        sl = x.get("send_lateness") or {}
        late = (f"{int(sl['sent_late']):,} (p99 {float(sl['p99_ms']):.1f} ms)" if "sent_late" in sl else "—")
        lines.append(f"| {pct_}% | {float(x['rate']):,.0f} | {float(x['jobs_per_s']):,.0f} | {float(lat['p50']):.2f} | "
                     f"{float(lat['p99']):.2f} | {float(lat['p999']):.2f} | {float(lat['max']):.2f} | {late} | "
                     f"{float(x['client_cpu_cores']):.2f} | {f'{server:.2f}' if server is not None else '—'} | "
                     f"{errs} |")
    lines.append("")
    curve_png = os.path.join(os.path.dirname(os.path.abspath(png_path)), "latency-load.png")
    if plot_curve(points, perf_dir, curve_png):  # its script and data in PERF_DIR, as the PNG's
        rel = os.path.relpath(curve_png, os.path.dirname(os.path.abspath(doc_path)))
        lines.append(f"![Latency against offered load]({rel})")
        lines.append("")
        lines.append("p50, p99 and p99.9 (log scale) against the offered load in percent of the closed-loop capacity.")
        lines.append("")
    return lines


def gnuplot_terminal(gnuplot, size):
    try:
        listed = subprocess.run([gnuplot, "-e", "set terminal"], capture_output=True, text=True, timeout=30)
        terms = listed.stdout + listed.stderr  # gnuplot lists its terminals on stderr
    except (OSError, subprocess.SubprocessError):
        terms = ""
    if "pngcairo" in terms:
        return f"pngcairo size {size} font 'DejaVu Sans,10'"
    return f"png size {size}"


def plot_curve(points, out_dir, png_path):
    gnuplot = shutil.which("gnuplot")
    if not gnuplot:
        return os.path.exists(png_path)
    gp = [
        "# Generated by scripts/perf_report.py: latency against offered load.",
        f"set terminal {gnuplot_terminal(gnuplot, '900,600')}",
        f"set output '{png_path}'",
        "set title 'fflight: latency against offered load (1k vertices x 8 lights, binary, open loop)'",
        "set logscale y",
        "set xlabel 'offered load (% of the closed-loop capacity)'",
        "set ylabel 'latency from due time (ms)'",
        "set grid xtics ytics mytics",
        "set key top left",
        "set xrange [0:100]",
        "$d << EOD",
    ]
    gp.extend(f"{p} {max(float(x['latency_ms']['p50']), 1e-3):.6g} {max(float(x['latency_ms']['p99']), 1e-3):.6g} "
              f"{max(float(x['latency_ms']['p999']), 1e-3):.6g}" for p, x in points)
    gp.append("EOD")
    gp.append("plot $d using 1:2 with linespoints lw 2 pt 5 title 'p50', "
              "$d using 1:3 with linespoints lw 2 pt 7 title 'p99', "
              "$d using 1:4 with linespoints lw 2 pt 9 title 'p99.9'")
    script = os.path.join(out_dir, "latency-load.gp")
    with open(script, "w", encoding="utf-8") as f:
        f.write("\n".join(gp) + "\n")
    done = subprocess.run([gnuplot, script], capture_output=True, text=True)
    if done.returncode != 0:
        print(f"perf_report: gnuplot failed:\n{done.stderr}", file=sys.stderr)
        return False
    return True


def plot(rows, limits, perf_dir, png_path):
    """Writes PERF_DIR/performance.gp (data inline) and runs gnuplot on it; whether a PNG was made."""
    series = []
    for p, label in PATHS:
        points = sorted((v, r["v"]) for (q, v, l), r in rows.items() if q == p and l == 8)
        if points:
            series.append((label, points))
    if not series:
        return False
    gnuplot = shutil.which("gnuplot")
    terminal = gnuplot_terminal(gnuplot, "900,700") if gnuplot else "png size 900,700"
    all_v = sorted({v for _, pts in series for v, _ in pts})
    gp = [
        "# Generated by scripts/perf_report.py: throughput against mesh size, 8 lights.",
        f"set terminal {terminal}",
        f"set output '{os.path.abspath(png_path)}'",
        "set title 'fflight: throughput against mesh size (benchmark scene, 8 lights)'",
        "set logscale xy",
        "set xlabel 'mesh size (vertices)'",
        "set ylabel 'throughput (vertices/s)'",
        "set format y '10^{%L}'",
        "set grid xtics ytics mytics",
        "set key below horizontal maxrows 4 Left reverse width 2",
        "set samples 2  # the ceilings: one segment each, so that their dashes show",
        f"set xrange [{all_v[0] / 1.6}:{all_v[-1] * 1.6}]",
        "set xtics (" + ", ".join(f"'{size_label(v)}' {v}" for v in all_v) + ")",
    ]
    plots = []
    for i, (label, pts) in enumerate(series):
        gp.append(f"$d{i} << EOD")
        gp.extend(f"{v} {y:.6g}" for v, y in pts)
        gp.append("EOD")
        plots.append(f"$d{i} using 1:2 with linespoints lw 2 pt {i + 4} title '{label}'")
    if limits:
        memory = limits["memory_gbs"] * 1e9 / limits["bytes"]
        compute = limits["fma_gflops"] * 1e9 / (limits["flops"] * 8)
        plots.append(f"{memory:.6g} with lines dt (8,6) lw 1.5 lc rgb '#777777' title 'memory bandwidth ceiling (40 B/vertex)'")
        plots.append(f"{compute:.6g} with lines dt (2,4) lw 2 lc rgb '#333333' title 'FMA peak ceiling (8 lights)'")
    gp.append("plot " + ", \\\n     ".join(plots))
    script = os.path.join(perf_dir, "performance.gp")
    with open(script, "w", encoding="utf-8") as f:
        f.write("\n".join(gp) + "\n")
    if not gnuplot:
        print("perf_report: gnuplot is not installed: no plot (apt-get install gnuplot-nox)", file=sys.stderr)
        return os.path.exists(png_path)
    done = subprocess.run([gnuplot, script], capture_output=True, text=True)
    if done.returncode != 0:
        print(f"perf_report: gnuplot failed:\n{done.stderr}", file=sys.stderr)
        return False
    return True


def write_doc(path, generated):
    with open(path, encoding="utf-8") as f:
        text = f.read()
    b, e = text.find(BEGIN), text.find(END)
    if b < 0 or e < b:
        raise SystemExit(f"perf_report: {path} lacks the markers {BEGIN} ... {END}")
    text = text[: b + len(BEGIN)] + "\n" + generated.rstrip() + "\n" + text[e:]
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    print(f"perf_report: wrote {path}", file=sys.stderr)


def main():
    root = ROOT
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--perf", default=os.path.join(root, "out", "perf"), help="directory of the JSON reports")
    ap.add_argument("--doc", default=os.path.join(root, "docs", "PERFORMANCE.md"), help="document to update")
    ap.add_argument("--png", default=os.path.join(root, "docs", "performance.png"), help="plot to write")
    ap.add_argument("--mode", choices=["full", "quick", "partial"], default="full")
    a = ap.parse_args()
    build(a.perf, a.doc, a.png, a.mode)


if __name__ == "__main__":
    main()
