// fflight report: runs of fflight bench (their --hdr-out logs) merged into
// one report; and the log a run writes, with what the merge needs of it.
#pragma once

#include <string>
#include <vector>

#include "bench_report.hpp"
#include "hdr_log.hpp"

namespace fflight::client {

// A run as its log keeps it: the report and when its measurement started (seconds since the epoch).
struct logged_run {
    bench_report report;
    double start_time = 0;
};

// The log of a run (--hdr-out): the corrected, uncorrected and send-lateness histograms over the
// whole run, and the report's figures in fflight's header lines.
hlog to_hlog(const logged_run& run);
// The reverse; throws std::runtime_error when the log is not one fflight bench wrote.
logged_run from_hlog(const hlog& log);

// The same from a report of fflight bench --json (its "histograms" and "start_unix_s"); its byte
// counts from its MB/s, its server sums from its means, its warm-up's seconds unknown (0).
logged_run from_json(const std::string& text);

// Runs merged: counts, bytes and errors summed, the histograms merged (the percentiles are the
// merged histograms', not averages), connections and rates summed, and the seconds the length of
// the union of the runs' spans [start, start + seconds]: runs at once (several machines on one
// server) give the sum of their rates, runs one after the other the rate over their total time.
// The runs must agree on the job (vertices, lights, encoding, format) and the loop (open or
// closed); a std::runtime_error names the first run (by `names`) that does not.
bench_report merge_runs(const std::vector<logged_run>& runs, const std::vector<std::string>& names);

}  // namespace fflight::client
