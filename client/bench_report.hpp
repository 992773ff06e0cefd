// fflight bench's report: the run's settings and what it measured, as text
// or (--json) as JSON, which the codec writes (fflight/report_codec.hpp).
#pragma once

#include <cstddef>
#include <string>

#include "bench_verdict.hpp"
#include "fflight/report_codec.hpp"
#include "job_mix.hpp"
#include "load_generator.hpp"

namespace fflight::client {

struct bench_report {
    load_settings settings;
    std::string encoding, format;
    std::size_t vertices = 0, lights = 0;  // the largest class's
    std::vector<job_class> classes;        // by class, as t.classes; empty: one of vertices x lights
    tally t;
    double seconds = 0;     // measured: 0 when no answer came in the measured time (no rates then)
    double cpu_cores = 0;   // the client's
    double start_time = 0;  // the measurement's start, seconds since the epoch
    bench_verdict verdict;

    // The figures of the JSON report: rates per second, latencies in ms; the histograms as
    // HdrHistogram encodes them (hdr_log).
    bench_summary summary() const;
    // The classes' summaries (their jobs, rates and latency), one per class of jobs.
    std::vector<bench_class_summary> class_summaries() const;
    // The vertices and vertex-lights of the measured jobs, over their classes.
    double measured_vertices() const;
    double measured_vertex_lights() const;
    void print_json() const;
    void print_text() const;
};

}  // namespace fflight::client
