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

// A limit of --max-p99, --max-latency or --max-error-rate, and how the run did against it.
struct threshold_summary {
    std::string name;     // "p99.9" (the corrected latency's percentile), "error_rate"
    std::string unit;     // "ms", or "" for a fraction
    double limit = 0;     // the largest value that passes
    double measured = 0;  // not finite (null) when nothing was measured
    bool passed = false;
};

// One interval of the time series (--interval): what was answered in it.
struct bench_interval {
    double start_s = 0, seconds = 0;  // after the measurement's start; its length
    std::uint64_t jobs = 0, errors = 0;
    double jobs_per_s = 0;
    double p50_ms = 0, p99_ms = 0, max_ms = 0;  // of its jobs' latency (corrected)
};

// One class of a run's jobs (--vertices and --lights as sizes with weights): its size, its share,
// and what its measured jobs did.
struct bench_class_summary {
    std::size_t vertices = 0, lights = 0;
    double weight = 1;  // the share of the jobs drawn for it
    std::uint64_t jobs = 0;
    double jobs_per_s = 0;
    double p50_ms = 0, p99_ms = 0, max_ms = 0;    // of its jobs' latency (corrected)
    std::map<std::string, std::uint64_t> errors;  // its failed jobs by error code
};

// A latency distribution, in milliseconds.
struct latency_summary {
    double min = 0, p50 = 0, p90 = 0, p99 = 0, p999 = 0, max = 0, mean = 0;
};

// A latency histogram as HdrHistogram encodes it (the client's hdr_log: the V2 compressed
// encoding as base64, values in nanoseconds), with its exact count, min, max and sum.
struct histogram_summary {
    std::string hdr;
    std::uint64_t count = 0, min_ns = 0, max_ns = 0, sum_ns = 0;
};

// One run of fflight bench: its settings, then what it measured.
struct bench_summary {
    std::vector<std::string> servers;  // host:port
    bool open_loop = false;            // "mode": "open" or "closed"
    double rate = 0;                   // jobs/s, of an open loop
    std::size_t connections = 0;
    std::string encoding, format;
    std::size_t vertices = 0, lights = 0;  // a job's (for mixed jobs, the largest class's: see classes)
    double seconds = 0;                    // measured, after the warm-up
    std::uint64_t jobs = 0;
    double jobs_per_s = 0, vertices_per_s = 0, vertex_lights_per_s = 0;
    double mb_per_s_out = 0, mb_per_s_in = 0;
    latency_summary latency_ms;                   // from each job's due time (open loop) or send
    latency_summary latency_uncorrected_ms;       // from the actual send
    std::map<std::string, std::uint64_t> errors;  // failed jobs by error code
    std::uint64_t reconnects = 0;
    // Connections the server said it was draining on (reopened, not failed), and the jobs sent
    // again because of it: answered unavailable there, or not answered before it closed.
    std::uint64_t drained = 0, resent = 0;
    bool interrupted = false;  // SIGINT or SIGTERM ended the run before its duration or requests
    double server_mean_queue_us = 0, server_mean_compute_us = 0, server_mean_batch = 0;  // over ok jobs
    double client_cpu_cores = 0;
    std::string arrival;            // the open loop's "constant" or "poisson"; "" (null) for the closed loop
    std::uint64_t seed = 0;         // poisson's generator's and a mix's draw's; null otherwise
    std::uint64_t warmup_jobs = 0;  // answered ok during the warm-up, not measured
    std::map<std::string, std::uint64_t> warmup_errors;  // failed during the warm-up, by error code
    // The open loop's send lateness: from each measured job's due time to its send.
    double late_after_ms = 0;               // a job sent later than this after its due time is late
    std::uint64_t sent = 0, sent_late = 0;  // measured jobs sent, and of them late
    double send_lateness_p99_ms = 0, send_lateness_max_ms = 0;
    bool fell_behind = false;  // over 1% sent late
    std::vector<threshold_summary> thresholds;
    std::vector<bench_interval> intervals;     // --interval's time series, in order; empty without it
    std::vector<bench_class_summary> classes;  // by class of job (one without a mix); their jobs add up to jobs
    int exit_status = 0;                       // the verdict: fflight bench's exit status
    std::vector<std::string> reasons;          // the verdict's reasons, as stderr says them
    double start_unix_s = 0;  // the measurement's start, seconds since the epoch (fflight report's spans)
    std::map<std::string, histogram_summary> histograms;  // "corrected", "uncorrected", "send_lateness"
};

// The report as JSON indented by two spaces, without a final newline.
std::string encode_bench_report(const bench_summary& r);

}  // namespace fflight
