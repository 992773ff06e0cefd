// fflight bench's verdict without a server: tallies made up for each case, judged with and without
// thresholds (bench_verdict.hpp), and --max-latency's values parsed. Linked into test_client.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "bench_verdict.hpp"
#include "command_line.hpp"

using namespace fflight::client;

namespace {

// A tally of `jobs` ok jobs with latencies 1, 2, ..., jobs ms.
tally healthy(std::uint64_t jobs) {
    tally t;
    t.jobs = jobs;
    for (std::uint64_t i = 1; i <= jobs; ++i) t.corrected.record(i * 1000000);
    return t;
}

double ms_at(const tally& t, double percentile) {
    return static_cast<double>(t.corrected.percentile(percentile)) / 1e6;
}

threshold latency(double percentile, double ms) { return {threshold::kind::latency, percentile, ms, "--max-latency"}; }
threshold error_rate(double f) { return {threshold::kind::error_rate, 0, f, "--max-error-rate"}; }

bool any_contains(const std::vector<std::string>& lines, const std::string& part) {
    for (const auto& l : lines)
        if (l.find(part) != std::string::npos) return true;
    return false;
}

}  // namespace

TEST_CASE("bench verdict: a healthy run exits 0 with no reasons, and meets a limit at its measured value",
          "[client][bench_verdict]") {
    const tally t = healthy(1000);
    const bench_verdict none = judge(t, {});
    CHECK(none.exit_status == 0);
    CHECK(none.reasons.empty());
    CHECK(none.checks.empty());

    const double p99 = ms_at(t, 99), p999 = ms_at(t, 99.9);
    const bench_verdict met = judge(t, {latency(99, p99), latency(99.9, p999), error_rate(0)});
    CHECK(met.exit_status == 0);
    CHECK(met.reasons.empty());
    REQUIRE(met.checks.size() == 3);
    CHECK(met.checks[0].measured == p99);
    CHECK(met.checks[1].measured == p999);
    CHECK(met.checks[2].measured == 0.0);
    for (const auto& c : met.checks) CHECK(c.passed);
}

TEST_CASE("bench verdict: a limit under the measured value exits 3, naming the threshold, value and limit",
          "[client][bench_verdict]") {
    const tally t = healthy(1000);
    const double p50 = ms_at(t, 50);
    const double limit = p50 * 0.9;
    const bench_verdict v = judge(t, {latency(99.9, 1e9), latency(50, limit)});
    CHECK(v.exit_status == bench_verdict::threshold_failed);
    REQUIRE(v.checks.size() == 2);
    CHECK(v.checks[0].passed);
    CHECK_FALSE(v.checks[1].passed);
    REQUIRE(v.reasons.size() == 1);
    INFO(v.reasons[0]);
    CHECK(v.reasons[0].find(latency(50, limit).option()) != std::string::npos);
    char measured[64];
    std::snprintf(measured, sizeof measured, "p50 %.6g ms", p50);
    CHECK(v.reasons[0].find(measured) != std::string::npos);
    CHECK(latency(50, limit).name() == "p50");
    CHECK(latency(99.9, 20).option() == "--max-latency 99.9:20");
    CHECK(threshold{threshold::kind::latency, 99, 10, "--max-p99"}.option() == "--max-p99 10");
}

TEST_CASE("bench verdict: a failed run exits 1 even when a threshold failed too", "[client][bench_verdict]") {
    tally t = healthy(100);
    t.errors["timeout"] = 1;
    const bench_verdict v = judge(t, {latency(50, 1e-6)});
    CHECK(v.exit_status == bench_verdict::run_failed);
    CHECK(any_contains(v.reasons, "1 error (timeout 1)"));
    CHECK(any_contains(v.reasons, "--max-latency 50:1e-06 failed"));
    REQUIRE(v.checks.size() == 1);
    CHECK_FALSE(v.checks[0].passed);

    tally behind = healthy(100);
    behind.sent = 100;
    behind.sent_late = 2;  // over 1%
    CHECK(judge(behind, {latency(50, 1e-6)}).exit_status == bench_verdict::run_failed);
    behind.sent_late = 1;  // not over 1%
    CHECK(judge(behind, {}).exit_status == 0);

    const bench_verdict nothing = judge(tally{}, {latency(99, 1e9)});
    CHECK(nothing.exit_status == bench_verdict::run_failed);
    CHECK(any_contains(nothing.reasons, "no job was measured"));
    REQUIRE(nothing.checks.size() == 1);
    CHECK(std::isnan(nothing.checks[0].measured));  // nothing measured meets no limit
    CHECK_FALSE(nothing.checks[0].passed);
}

TEST_CASE("bench verdict: --max-error-rate judges the errors by their share of the jobs attempted",
          "[client][bench_verdict]") {
    tally t = healthy(90);
    t.errors["timeout"] = 6;
    t.errors["connection_error"] = 4;
    const double rate = 10.0 / 100.0;
    CHECK(bench_verdict::error_rate(t) == rate);
    CHECK(judge(t, {}).exit_status == bench_verdict::run_failed);  // without it, any error fails the run

    const bench_verdict within = judge(t, {error_rate(rate)});
    CHECK(within.exit_status == 0);
    CHECK(within.reasons.empty());

    const bench_verdict over = judge(t, {error_rate(rate / 2)});
    CHECK(over.exit_status == bench_verdict::threshold_failed);
    REQUIRE(over.reasons.size() == 1);
    CHECK(any_contains(over.reasons, "--max-error-rate 0.05 failed: error rate 0.1 (10 errors of 100 jobs)"));

    t.warmup_errors["timeout"] = 1;  // the warm-up's errors still fail the run
    CHECK(judge(t, {error_rate(1)}).exit_status == bench_verdict::run_failed);
}

TEST_CASE("bench --max-latency: P:MS lists parsed, bad ones refused naming the option", "[client][bench_verdict]") {
    const auto list = parse_latency_thresholds("99.9:20,50:0.5,100:1e3", "--max-latency");
    REQUIRE(list.size() == 3);
    CHECK(list[0].percentile == 99.9);
    CHECK(list[0].limit == 20);
    CHECK(list[1].percentile == 50);
    CHECK(list[1].limit == 0.5);
    CHECK(list[2].percentile == 100);
    CHECK(list[2].limit == 1000);
    for (const auto& th : list) CHECK(th.what == threshold::kind::latency);

    for (const std::string bad : {"", "99", "99:", ":5", "0:5", "-1:5", "100.001:5", "50:0", "50:-1", "abc:1", "50:1,",
                                  "50:1,,99:2", "50:inf", "nan:1", "50:1:2"}) {
        INFO(bad);
        try {
            parse_latency_thresholds(bad, "--max-latency");
            FAIL("accepted");
        } catch (const usage_error& e) {
            CHECK(std::string(e.what()).find("--max-latency") != std::string::npos);
        }
    }
}
