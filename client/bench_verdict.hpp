// fflight bench's verdict: what was wrong with a run, the thresholds it had
// to meet (--max-p99, --max-latency, --max-error-rate, as k6's), and the exit
// status they make. Pure: a tally and the thresholds in, the verdict out, so
// a test can judge a tally made up for it.
//
// Exit status: 1 when the run itself failed (nothing measured, an error
// without --max-error-rate, an error during the warm-up, an open loop that
// fell behind its rate), else 3 when a threshold failed, else 0. A failed
// run's figures are no measurement of the server, so 1 goes before 3; its
// thresholds are judged and said all the same.
#pragma once

#include <string>
#include <vector>

#include "load_generator.hpp"

namespace fflight::client {

// A limit the run must meet.
struct threshold {
    enum class kind { latency, error_rate };
    kind what = kind::latency;
    double percentile = 0;  // latency: in (0, 100], of the corrected latency
    double limit = 0;       // latency: ms, over zero; error_rate: a fraction in [0, 1]
    std::string given_by;   // the option: "--max-p99", "--max-latency", "--max-error-rate"

    std::string name() const;    // "p99.9", "error_rate"
    std::string option() const;  // the option and value that set it, for messages: "--max-latency 99.9:20"
};

// --max-latency's value, "P:MS" or several comma-separated ("99:10,99.9:20"); `option` names the
// option in the usage_error that a bad value throws.
std::vector<threshold> parse_latency_thresholds(const std::string& text, const std::string& option);

struct bench_verdict {
    struct check {
        threshold limit;
        double measured = 0;  // NaN when nothing was measured
        bool passed = false;
    };
    static constexpr int run_failed = 1, threshold_failed = 3;

    int exit_status = 0;
    std::vector<std::string> reasons;  // one line each, without the "fflight bench: " of stderr
    std::vector<check> checks;         // every threshold, in the order given

    // Errors over the jobs attempted (ok jobs and errors); 0 when none was.
    static double error_rate(const tally& t);
};

bench_verdict judge(const tally& t, const std::vector<threshold>& thresholds);

}  // namespace fflight::client
