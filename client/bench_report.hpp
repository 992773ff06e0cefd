// fflight bench's report: the run's settings and what it measured, as text
// or (--json) as JSON, which the codec writes (fflight/report_codec.hpp).
#pragma once

#include <cstddef>
#include <string>

#include "bench_verdict.hpp"
#include "fflight/report_codec.hpp"
#include "load_generator.hpp"

namespace fflight::client {

struct bench_report {
    load_settings settings;
    std::string encoding, format;
    std::size_t vertices = 0, lights = 0;
    tally t;
    double seconds = 0;     // measured
    double cpu_cores = 0;   // the client's
    double start_time = 0;  // the measurement's start, seconds since the epoch
    bench_verdict verdict;

    // The figures of the JSON report: rates per second, latencies in ms; the histograms as
    // HdrHistogram encodes them (hdr_log).
    bench_summary summary() const;
    void print_json() const;
    void print_text() const;
};

}  // namespace fflight::client
