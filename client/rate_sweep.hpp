// fflight bench --rate-sweep FROM:TO:STEP --step-duration S: the open loop at FROM, FROM+STEP,
// ... up to TO jobs/s, S seconds a step, each step judged as a single run is (bench_verdict:
// the thresholds, errors, falling behind) and by whether the server kept the rate; the knee is
// the highest rate whose step, and every step below it, passed. The sweep stops after the first
// step that fails: the rates above it would only load an overloaded server more.
//
// Warm-up: the first step warms up for --warmup (the server's programs and buffers), each later
// step for a tenth of --step-duration (at most --warmup), its connections opened afresh.
//
// Exit status: 0 when a knee was found; 3 when even the first step failed; 1 when the first step
// measured no job at all (no server, every job refused: nothing was judged).
//
// The parsing, the judging of a step, the knee and the table are pure and tested without a
// server; run_sweep() runs the steps.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "bench_report.hpp"
#include "bench_verdict.hpp"
#include "command_line.hpp"
#include "load_generator.hpp"
#include "request_template.hpp"

namespace fflight::client {

struct sweep_plan {
    static constexpr std::size_t max_steps = 100;

    double from = 0, to = 0, step = 0;  // jobs/s
    double step_seconds = 5;
    double first_warmup_s = 1, warmup_s = 0;  // the first step's, each later step's

    std::vector<double> rates() const;  // from, from + step, ... while <= to
};

// "FROM:TO:STEP" (numbers of jobs/s); usage_error unless FROM > 0, STEP > 0, TO >= FROM and at most
// max_steps steps.
sweep_plan parse_rate_sweep(const std::string& text);
// The sweep of --rate-sweep and --step-duration, or nothing without --rate-sweep; usage_error for
// the options it excludes (--rate, --concurrency, --duration, --requests, --warmup-requests,
// --interval) and for --step-duration without it.
std::optional<sweep_plan> read_sweep(const command_line& cl);

// A step kept its rate when its answers (ok or not) came at this share of the rate its schedule
// sent jobs at, at least: below, the server was queueing what it could not serve.
inline constexpr double kept_up_share = 0.9;

struct sweep_step {
    double offered = 0;                                      // jobs/s asked
    double achieved = 0;                                     // ok jobs/s over `seconds`
    double seconds = 0;                                      // measured, and the step's length at least
    double p50_ms = 0, p99_ms = 0, p999_ms = 0, max_ms = 0;  // corrected
    std::uint64_t jobs = 0, errors = 0, sent = 0, late = 0;  // late: sent over tally::late_after late
    bool kept_up = true;
    bench_verdict verdict;  // judge()'s, and the kept-rate check (exit status 1 when it failed)
    bench_summary summary;  // the step as a single run's report (--json)

    bool passed() const { return verdict.exit_status == 0; }
};

// A step of `offered` jobs/s that ran `step_seconds` and measured `t` over `measured_seconds`.
sweep_step judge_step(double offered, const tally& t, double measured_seconds, double step_seconds,
                      const std::vector<threshold>& thresholds);

// The knee: the last step of the passing steps the sweep starts with (an index into `steps`, in
// the order run, rates rising); nothing when the first step failed or there is none.
std::optional<std::size_t> find_knee(const std::vector<sweep_step>& steps);
// 0 with a knee; 1 when the first step measured no job (or none ran); else 3.
int sweep_exit_status(const std::vector<sweep_step>& steps, std::optional<std::size_t> knee);

// What a step had to meet, in words, for the report.
std::string sweep_criterion(const std::vector<threshold>& thresholds);

struct sweep_result {
    sweep_plan plan;
    std::vector<sweep_step> steps;
    std::optional<std::size_t> knee;
    bool stopped_early = false;  // a step failed before the last rate
    int exit_status = 0;
    std::vector<std::string> reasons;  // for stderr, without "fflight bench: "
};

// Finds the knee and the exit status of `steps`, run for `plan`.
sweep_result conclude_sweep(const sweep_plan& plan, std::vector<sweep_step> steps);

// The table (one line a step: offered and achieved rate, p50, p99, p99.9 and max in ms, errors,
// late jobs, verdict), the failed step's reasons and the knee's line.
std::string sweep_table(const sweep_result& r, const bench_report& base, const std::vector<threshold>& thresholds);
// The JSON report: the settings, the sweep, each step (a single run's report with "passed" and
// "kept_up"), the knee (null without one), the exit status and the reasons.
std::string sweep_json(const sweep_result& r, const bench_report& base, const std::vector<threshold>& thresholds);

// Runs the sweep over `base`'s servers with `requests` (job number `id` sends
// requests[class_of(id)]: a mix, or one request), prints its table or (json) its JSON report and
// the reasons on stderr, and writes the plot to `plot` (empty: none); `live`: a progress line a
// step. Its exit status.
int run_sweep(const sweep_plan& plan, const bench_report& base, const std::vector<request_template>& requests,
              const std::function<std::size_t(std::uint64_t)>& class_of, const std::vector<threshold>& thresholds,
              bool json, bool live, const std::string& plot);

}  // namespace fflight::client
