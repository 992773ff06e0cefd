// fflight bench's report (--json): what a run measured, as a plain struct,
// and its JSON text. scripts/perf_report.py, bench.sh and soak.sh and
// test_client read that text, so its keys, their order and the numbers'
// forms are an interface: counts are JSON integers, rates and times
// fractions, and a value that is not finite is null.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace fflight {

// A latency distribution, in milliseconds.
struct latency_summary {
    double min = 0, p50 = 0, p90 = 0, p99 = 0, p999 = 0, max = 0, mean = 0;
};

// One run of fflight bench: its settings, then what it measured.
struct bench_summary {
    std::vector<std::string> servers;  // host:port
    bool open_loop = false;            // "mode": "open" or "closed"
    double rate = 0;                   // jobs/s, of an open loop
    std::size_t connections = 0;
    std::string encoding, format;
    std::size_t vertices = 0, lights = 0;  // a job's
    double seconds = 0;                    // measured, after the warm-up
    std::uint64_t jobs = 0;
    double jobs_per_s = 0, vertices_per_s = 0, vertex_lights_per_s = 0;
    double mb_per_s_out = 0, mb_per_s_in = 0;
    latency_summary latency_ms;                   // from each job's due time (open loop) or send
    latency_summary latency_uncorrected_ms;       // from the actual send
    std::map<std::string, std::uint64_t> errors;  // failed jobs by error code
    std::uint64_t reconnects = 0;
    double server_mean_queue_us = 0, server_mean_compute_us = 0, server_mean_batch = 0;  // over ok jobs
    double client_cpu_cores = 0;
};

// The report as JSON indented by two spaces, without a final newline.
std::string encode_bench_report(const bench_summary& r);

}  // namespace fflight
