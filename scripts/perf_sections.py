"""The sections of docs/PERFORMANCE.md that compare runs of one bench.sh run
with each other (`fflight bench --json` reports), each target a ratio within
the run:
- mixed_*.json, overload_*.json (the scheduling issue): the small jobs'
  latency alone and beside a stream of big jobs, the stream's throughput alone
  and beside them, the goodput of an open loop offered twice the small jobs'
  closed-loop capacity;
- scenes_*.json (the scenes issue): one mesh as a plain job and as scenes of
  1, 10, 100 and 1,000 objects;
- tls_*.json (the TLS issue): the same runs over plaintext and over TLS."""

# The small jobs' p99 beside the stream at most this multiple of their p99
# alone, and under this many ms; the stream keeps this share of its
# throughput alone; the goodput under overload this share of the closed-loop
# capacity.
SMALL_P99_RATIO = 3.0
SMALL_P99_MS = 10.0
STREAM_SHARE = 0.80
GOODPUT_SHARE = 0.90
# 1,000 objects keep this share of the plain mesh's vertices/s.
SCENES_SHARE = 0.70
# Over TLS: the big jobs keep this share of plaintext's vertices/s, the small
# ones this share of its jobs/s.
TLS_BIG_SHARE = 0.70
TLS_SMALL_SHARE = 0.80


def is_section(name):
    return name.startswith(("mixed_", "overload_", "scenes_", "tls_"))


def _errors(x):
    return sum(x.get("errors", {}).values())


def _verdict(ok):
    return "**PASS**" if ok else "**FAIL**"


def _by_name(mixed):
    return {x["_file"][: -len(".json")]: x for x in mixed}


def _size(v):
    v = int(v)
    return f"{v >> 20}M" if v >= 1 << 20 and v % (1 << 20) == 0 else (f"{v >> 10}k" if v % 1024 == 0 else str(v))


def _share_row(label, a, b, key, share, unit, scale):
    """A target row: run b keeps `share` of run a's `key`."""
    if not a or not b or float(a[key]) <= 0:
        return f"| {label} | not measured | — |"
    x, y = float(a[key]), float(b[key])
    ok = y >= share * x and not _errors(b)
    return (f"| {label} | {y / scale:,.1f} against {x / scale:,.1f} {unit} ({y / x:.0%})"
            f"{f', {_errors(b)} errors' if _errors(b) else ''} | {_verdict(ok)} |")


def targets(mixed, small):
    """Rows of the targets table. small: bench.sh's small_*.json (the closed-loop capacity)."""
    runs = _by_name(mixed)
    rows = []
    alone, beside = runs.get("mixed_small_alone"), runs.get("mixed_small_beside")
    label = (f"small jobs beside a stream of big jobs: p99 ≤ {SMALL_P99_RATIO:g}× their p99 alone "
             f"and < {SMALL_P99_MS:g} ms")
    if alone and beside and int(alone.get("jobs", 0)) and int(beside.get("jobs", 0)):
        a, b = float(alone["latency_ms"]["p99"]), float(beside["latency_ms"]["p99"])
        ok = a > 0 and b <= SMALL_P99_RATIO * a and b < SMALL_P99_MS and not _errors(beside)
        rows.append(f"| {label} | p99 {b:.2f} ms beside, {a:.2f} ms alone ({b / a if a > 0 else float('inf'):.1f}×)"
                    f"{f', {_errors(beside)} errors' if _errors(beside) else ''} | {_verdict(ok)} |")
    else:
        rows.append(f"| {label} | not measured | — |")
    s_alone, s_beside = runs.get("mixed_big_alone"), runs.get("mixed_big_beside")
    label = f"the big-job stream keeps ≥ {STREAM_SHARE:.0%} of its throughput alone"
    if s_alone and s_beside and float(s_alone["vertices_per_s"]) > 0:
        a, b = float(s_alone["vertices_per_s"]), float(s_beside["vertices_per_s"])
        rows.append(f"| {label} | {b / 1e6:.1f} M vertices/s beside, {a / 1e6:.1f} alone ({b / a:.0%}) | "
                    f"{_verdict(b >= STREAM_SHARE * a and not _errors(s_beside))} |")
    else:
        rows.append(f"| {label} | not measured | — |")
    over = runs.get("overload_binary_1024x8_2x")
    closed = next((x for x in small if x.get("mode", "closed") == "closed" and int(x["vertices"]) == 1024), None)
    label = f"goodput offered 2× the capacity ≥ {GOODPUT_SHARE:.0%} of the closed-loop capacity"
    if over and closed and float(closed["jobs_per_s"]) > 0:
        g, c = float(over["jobs_per_s"]), float(closed["jobs_per_s"])
        rows.append(f"| {label} | {g:,.0f} jobs/s answered ok of {float(over['rate']):,.0f} offered; "
                    f"capacity {c:,.0f} ({g / c:.0%}) | {_verdict(g >= GOODPUT_SHARE * c)} |")
    else:
        rows.append(f"| {label} | not measured | — |")
    # Scenes: 1,000 objects against the plain mesh.
    scenes = {k: x for k, x in runs.items() if k.startswith("scenes_")}
    plain = next((x for k, x in scenes.items() if k.endswith("_mesh")), None)
    many = next((x for k, x in scenes.items() if k.endswith("_o1000")), None)
    rows.append(_share_row(f"a scene of 1,000 objects ≥ {SCENES_SHARE:.0%} of one mesh of the same vertices",
                           plain, many, "vertices_per_s", SCENES_SHARE, "M vertices/s", 1e6))
    # TLS against plaintext.
    tls = {k: x for k, x in runs.items() if k.startswith("tls_")}
    big = [(k, x) for k, x in tls.items() if int(x["vertices"]) > 1024]
    small_ = [(k, x) for k, x in tls.items() if int(x["vertices"]) <= 1024]

    def pair(runs_):
        return (next((x for k, x in runs_ if k.startswith("tls_plain_")), None),
                next((x for k, x in runs_ if k.startswith("tls_tls_")), None))

    a, b = pair(big)
    rows.append(_share_row(f"binary big jobs over TLS ≥ {TLS_BIG_SHARE:.0%} of plaintext's vertices/s", a, b,
                           "vertices_per_s", TLS_BIG_SHARE, "M vertices/s", 1e6))
    a, b = pair(small_)
    rows.append(_share_row(f"small jobs over TLS ≥ {TLS_SMALL_SHARE:.0%} of plaintext's jobs/s", a, b, "jobs_per_s",
                           TLS_SMALL_SHARE, "jobs/s", 1))
    return rows


def section(mixed):
    """The mixed-load table: one row per run."""
    runs = _by_name(mixed)
    order = [("mixed_small_alone", "small jobs alone"), ("mixed_big_alone", "big-job stream alone"),
             ("mixed_small_beside", "small jobs beside the stream"), ("mixed_big_beside", "the stream beside them"),
             ("overload_binary_1024x8_2x", "small jobs offered 2× the capacity")]
    present = [(runs[k], what) for k, what in order if k in runs]
    lines = _scenes_and_tls(runs)
    if not present:
        return lines
    lines += ["### Mixed load and overload", "",
             "Small jobs (1k vertices × 8 lights, binary, open loop, latency from each job's due time) alone and "
             "beside one connection streaming big jobs (closed loop, 8 lights), on one fflightd; then small jobs "
             "offered twice the closed-loop capacity. `busy` answers are the server refusing work it could not "
             "start in time; goodput counts only the jobs answered ok.", "",
             "| run | vertices × lights | connections | offered jobs/s | jobs/s ok | M vertices/s | p50 ms | p99 ms | "
             "max ms | busy | other errors |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for x, what in present:
        lat = x["latency_ms"]
        errs = dict(x.get("errors", {}))
        busy = errs.pop("busy", 0)
        rate = float(x.get("rate") or 0)
        lines.append(f"| {what} | {_size(x['vertices'])} × {x['lights']} | {x['connections']} | "
                     f"{f'{rate:,.0f}' if rate > 0 else 'closed loop'} | {float(x['jobs_per_s']):,.1f} | "
                     f"{float(x['vertices_per_s']) / 1e6:.1f} | {float(lat['p50']):.2f} | {float(lat['p99']):.2f} | "
                     f"{float(lat['max']):.2f} | {busy} | {sum(errs.values())} |")
    lines.append("")
    return lines


def _scenes_and_tls(runs):
    lines = []
    scenes = sorted(((k, x) for k, x in runs.items() if k.startswith("scenes_")),
                    key=lambda kx: -1 if kx[0].endswith("_mesh") else int(kx[0].rsplit("_o", 1)[1]))
    if scenes:
        lines += ["### Scenes: one mesh as many objects", "",
                  "The same vertices end to end (binary, 8 lights, 2 connections, closed loop): as a plain job, and "
                  "as a scene of N objects (`fflight bench --objects N`: the mesh cut into N objects with their own "
                  "modelviews and materials under the same lights).", "",
                  "| job | vertices × lights | jobs/s | M vertices/s | p50 ms | p99 ms | errors |",
                  "|---|---|---:|---:|---:|---:|---:|"]
        for k, x in scenes:
            what = "one mesh" if k.endswith("_mesh") else f"{int(k.rsplit('_o', 1)[1]):,} object(s)"
            lat = x["latency_ms"]
            lines.append(f"| {what} | {_size(x['vertices'])} × {x['lights']} | {float(x['jobs_per_s']):,.1f} | "
                         f"{float(x['vertices_per_s']) / 1e6:.1f} | {float(lat['p50']):.2f} | "
                         f"{float(lat['p99']):.2f} | {_errors(x)} |")
        lines.append("")
    tls = sorted(((k, x) for k, x in runs.items() if k.startswith("tls_")),
                 key=lambda kx: (-int(kx[1]["vertices"]), kx[0]))
    if tls:
        lines += ["### TLS beside plaintext", "",
                  "Two fflightd on 127.0.0.1, one with the test certificates (scripts/make_test_certs.sh, EC P-256), "
                  "the same closed-loop runs on each, one after the other.", "",
                  "| transport | vertices × lights | connections | jobs/s | M vertices/s | p50 ms | p99 ms | "
                  "client cores | errors |",
                  "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
        for k, x in tls:
            lat = x["latency_ms"]
            lines.append(f"| {'TLS' if k.startswith('tls_tls_') else 'plaintext'} | {_size(x['vertices'])} × "
                         f"{x['lights']} | {x['connections']} | {float(x['jobs_per_s']):,.1f} | "
                         f"{float(x['vertices_per_s']) / 1e6:.1f} | {float(lat['p50']):.2f} | {float(lat['p99']):.2f} | "
                         f"{float(x['client_cpu_cores']):.2f} | {_errors(x)} |")
        lines.append("")
    return lines
