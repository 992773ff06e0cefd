"""The mixed-load and overload part of docs/PERFORMANCE.md (scripts/bench.sh's
mixed_*.json and overload_*.json, `fflight bench --json` reports): the small
jobs' latency alone and beside a stream of big jobs, the stream's throughput
alone and beside them, and the goodput of an open loop offered twice the small
jobs' closed-loop capacity. The targets are the scheduling issue's, each a
ratio within one run."""

# The small jobs' p99 beside the stream at most this multiple of their p99
# alone, and under this many ms; the stream keeps this share of its
# throughput alone; the goodput under overload this share of the closed-loop
# capacity.
SMALL_P99_RATIO = 3.0
SMALL_P99_MS = 10.0
STREAM_SHARE = 0.80
GOODPUT_SHARE = 0.90


def is_mixed(name):
    return name.startswith(("mixed_", "overload_"))


def _errors(x):
    return sum(x.get("errors", {}).values())


def _verdict(ok):
    return "**PASS**" if ok else "**FAIL**"


def _by_name(mixed):
    return {x["_file"][: -len(".json")]: x for x in mixed}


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
    return rows


def section(mixed):
    """The mixed-load table: one row per run."""
    runs = _by_name(mixed)
    order = [("mixed_small_alone", "small jobs alone"), ("mixed_big_alone", "big-job stream alone"),
             ("mixed_small_beside", "small jobs beside the stream"), ("mixed_big_beside", "the stream beside them"),
             ("overload_binary_1024x8_2x", "small jobs offered 2× the capacity")]
    present = [(runs[k], what) for k, what in order if k in runs]
    if not present:
        return []
    lines = ["### Mixed load and overload", "",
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
        v = int(x["vertices"])
        size = f"{v >> 20}M" if v >= 1 << 20 and v % (1 << 20) == 0 else (f"{v >> 10}k" if v % 1024 == 0 else str(v))
        lines.append(f"| {what} | {size} × {x['lights']} | {x['connections']} | "
                     f"{f'{rate:,.0f}' if rate > 0 else 'closed loop'} | {float(x['jobs_per_s']):,.1f} | "
                     f"{float(x['vertices_per_s']) / 1e6:.1f} | {float(lat['p50']):.2f} | {float(lat['p99']):.2f} | "
                     f"{float(lat['max']):.2f} | {busy} | {sum(errs.values())} |")
    lines.append("")
    return lines
