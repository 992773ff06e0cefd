// bench_verdict: the run's failures, then its thresholds.
#include "bench_verdict.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "command_line.hpp"
#include "number_text.hpp"

namespace fflight::client {

namespace {

// "code n", with the server's message for its error codes: "unauthorized 3: token: ...".
std::string error_list(const tally& t, const std::map<std::string, std::uint64_t>& errors) {
    std::string l;
    for (const auto& [code, n] : errors) {
        l += (l.empty() ? "" : ", ") + code + " " + std::to_string(n);
        if (const auto m = t.error_messages.find(code); m != t.error_messages.end()) l += ": " + m->second;
    }
    return l;
}

bool tolerates_errors(const std::vector<threshold>& thresholds) {
    for (const auto& th : thresholds)
        if (th.what == threshold::kind::error_rate) return true;
    return false;
}

// The run's own failures: each a reason for exit status 1.
std::vector<std::string> run_failures(const tally& t, bool errors_judged_by_threshold) {
    std::vector<std::string> reasons;
    if (t.jobs == 0) reasons.push_back("no job was measured");  // a run that measured no job proves nothing
    if (const std::uint64_t n = t.error_count(); n > 0 && !errors_judged_by_threshold)
        reasons.push_back(std::to_string(n) + " error" + (n == 1 ? "" : "s") + " (" + error_list(t, t.errors) + ")");
    if (t.fell_behind()) {
        char buf[256];
        std::snprintf(buf, sizeof buf,
                      "the open loop fell behind its rate: %llu of %llu jobs went out over %lld ms late "
                      "(send lateness p99 %.1f ms, max %.1f ms)",
                      static_cast<unsigned long long>(t.sent_late), static_cast<unsigned long long>(t.sent),
                      static_cast<long long>(tally::late_after.count()),
                      static_cast<double>(t.send_lateness.percentile(99)) / 1e6,
                      static_cast<double>(t.send_lateness.max()) / 1e6);
        reasons.emplace_back(buf);
    }
    if (!t.warmup_errors.empty())
        reasons.push_back("errors during the warm-up, not measured (" + error_list(t, t.warmup_errors) + ")");
    return reasons;
}

bench_verdict::check measure(const tally& t, const threshold& th) {
    bench_verdict::check c{th, 0, false};
    if (th.what == threshold::kind::error_rate) {
        c.measured = bench_verdict::error_rate(t);
    } else {
        c.measured = t.corrected.count() ? static_cast<double>(t.corrected.percentile(th.percentile)) / 1e6
                                         : std::numeric_limits<double>::quiet_NaN();
    }
    c.passed = c.measured <= th.limit;  // NaN: nothing measured meets no limit
    return c;
}

std::string failure(const tally& t, const bench_verdict::check& c) {
    const threshold& th = c.limit;
    if (th.what == threshold::kind::error_rate)
        return "threshold " + th.option() + " failed: error rate " + short_number(c.measured) + " (" +
               std::to_string(t.error_count()) + " errors of " + std::to_string(t.jobs + t.error_count()) +
               " jobs), over the limit " + short_number(th.limit);
    if (std::isnan(c.measured)) return "threshold " + th.option() + " failed: no latency was measured";
    return "threshold " + th.option() + " failed: latency " + th.name() + " " + short_number(c.measured) +
           " ms, over the limit " + short_number(th.limit) + " ms";
}

}  // namespace

std::string threshold::name() const { return what == kind::error_rate ? "error_rate" : "p" + short_number(percentile); }

std::string threshold::option() const {
    if (what == kind::error_rate || given_by == "--max-p99") return given_by + " " + short_number(limit);
    return given_by + " " + short_number(percentile) + ":" + short_number(limit);
}

std::vector<threshold> parse_latency_thresholds(const std::string& text, const std::string& option) {
    std::vector<threshold> out;
    std::size_t from = 0;
    for (;;) {
        const std::size_t comma = text.find(',', from);
        const std::string item = text.substr(from, comma == std::string::npos ? std::string::npos : comma - from);
        const std::size_t colon = item.find(':');
        threshold th;
        th.given_by = option;
        if (colon == std::string::npos || !read_number(item.substr(0, colon), th.percentile) ||
            !read_number(item.substr(colon + 1), th.limit))
            throw usage_error("bench: " + option + ": '" + item + "' is not PERCENTILE:MS (e.g. 99.9:20)");
        if (!(th.percentile > 0 && th.percentile <= 100))
            throw usage_error("bench: " + option + ": '" + item + "': the percentile is not in (0, 100]");
        if (!(th.limit > 0)) throw usage_error("bench: " + option + ": '" + item + "': the limit is not over zero");
        out.push_back(th);
        if (comma == std::string::npos) break;
        from = comma + 1;
    }
    return out;
}

double bench_verdict::error_rate(const tally& t) {
    const std::uint64_t errors = t.error_count(), attempted = t.jobs + errors;
    return attempted ? static_cast<double>(errors) / static_cast<double>(attempted) : 0.0;
}

bench_verdict judge(const tally& t, const std::vector<threshold>& thresholds) {
    bench_verdict v;
    v.reasons = run_failures(t, tolerates_errors(thresholds));
    if (!v.reasons.empty()) v.exit_status = bench_verdict::run_failed;
    for (const auto& th : thresholds) {
        v.checks.push_back(measure(t, th));
        if (v.checks.back().passed) continue;
        v.reasons.push_back(failure(t, v.checks.back()));
        if (v.exit_status == 0) v.exit_status = bench_verdict::threshold_failed;
    }
    return v;
}

}  // namespace fflight::client
