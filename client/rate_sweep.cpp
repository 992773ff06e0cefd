// rate_sweep: the plan from the command line, a step's verdict, the knee, the table and the JSON
// report, and the loop that runs the steps.
#include "rate_sweep.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>

#include <nlohmann/json.hpp>

#include "number_text.hpp"
#include "plot.hpp"
#include "progress.hpp"

namespace fflight::client {

namespace {

double ms(std::uint64_t ns) { return static_cast<double>(ns) / 1e6; }

std::size_t step_count(double from, double to, double step) {
    // Less a rounding error's worth: 0.1:0.3:0.1 has three steps.
    return static_cast<std::size_t>(std::floor((to - from) / step + 1e-9)) + 1;
}

}  // namespace

std::vector<double> sweep_plan::rates() const {
    std::vector<double> out;
    const std::size_t n = step_count(from, to, step);
    for (std::size_t k = 0; k < n; ++k) out.push_back(from + static_cast<double>(k) * step);
    return out;
}

sweep_plan parse_rate_sweep(const std::string& text) {
    const std::string what = "bench: --rate-sweep: '" + text + "'";
    const std::size_t a = text.find(':'), b = a == std::string::npos ? a : text.find(':', a + 1);
    sweep_plan p;
    if (b == std::string::npos || text.find(':', b + 1) != std::string::npos ||
        !read_number(text.substr(0, a), p.from) || !read_number(text.substr(a + 1, b - a - 1), p.to) ||
        !read_number(text.substr(b + 1), p.step))
        throw usage_error(what + " is not FROM:TO:STEP (jobs/s, e.g. 100:1000:100)");
    if (!(p.from > 0)) throw usage_error(what + ": FROM is not over zero");
    if (!(p.step > 0)) throw usage_error(what + ": STEP is not over zero");
    if (!(p.to >= p.from)) throw usage_error(what + ": TO is below FROM");
    if (step_count(p.from, p.to, p.step) > sweep_plan::max_steps)
        throw usage_error(what + ": over " + std::to_string(sweep_plan::max_steps) + " steps");
    return p;
}

std::optional<sweep_plan> read_sweep(const command_line& cl) {
    if (!cl.has("--rate-sweep")) {
        if (cl.has("--step-duration")) throw usage_error("bench: --step-duration is for --rate-sweep");
        return std::nullopt;
    }
    for (const char* other : {"--rate", "--concurrency", "--duration", "--requests", "--warmup-requests", "--interval"})
        if (cl.has(other))
            throw usage_error(std::string("bench: --rate-sweep and ") + other +
                              " exclude each other (the sweep sets each step's rate and --step-duration its length)");
    if (cl.has("--hdr-out"))
        throw usage_error(
            "bench: --rate-sweep and --hdr-out exclude each other (a sweep's steps are separate runs; "
            "--json gives each step's histograms)");
    sweep_plan p = parse_rate_sweep(cl.get("--rate-sweep"));
    p.step_seconds = std::chrono::duration<double>(cl.duration("--step-duration", true)).count();
    p.first_warmup_s = std::chrono::duration<double>(cl.duration("--warmup")).count();
    p.warmup_s = std::min(p.first_warmup_s, p.step_seconds / 10);
    return p;
}

sweep_step judge_step(double offered, const tally& t, double measured_seconds, double step_seconds,
                      const std::vector<threshold>& thresholds) {
    sweep_step s;
    s.offered = offered;
    // Over the step's length at least: its last jobs, due just before its end, are answered
    // after their latency, not at the end.
    s.seconds = std::max(measured_seconds, step_seconds);
    s.achieved = static_cast<double>(t.jobs) / s.seconds;
    const histogram& h = t.corrected;
    s.p50_ms = ms(h.percentile(50));
    s.p99_ms = ms(h.percentile(99));
    s.p999_ms = ms(h.percentile(99.9));
    s.max_ms = ms(h.max());
    s.jobs = t.jobs;
    s.errors = t.error_count();
    s.sent = t.sent;
    s.late = t.sent_late;
    s.verdict = judge(t, thresholds);
    // The rate the schedule sent at (Poisson's draws too) against the rate the answers came at.
    const double scheduled = static_cast<double>(t.sent) / step_seconds;
    const double answered = static_cast<double>(t.jobs + s.errors) / s.seconds;
    s.kept_up = t.sent == 0 || answered >= kept_up_share * scheduled;
    if (!s.kept_up) {
        s.verdict.reasons.push_back("did not keep the rate: answered " + short_number(answered) + " jobs/s, under " +
                                    short_number(100 * kept_up_share) + "% of the " + short_number(scheduled) +
                                    " sent");
        s.verdict.exit_status = bench_verdict::run_failed;
    }
    return s;
}

std::optional<std::size_t> find_knee(const std::vector<sweep_step>& steps) {
    std::optional<std::size_t> knee;
    for (std::size_t i = 0; i < steps.size() && steps[i].passed(); ++i) knee = i;
    return knee;
}

int sweep_exit_status(const std::vector<sweep_step>& steps, std::optional<std::size_t> knee) {
    if (knee) return 0;
    if (steps.empty() || steps.front().jobs == 0) return bench_verdict::run_failed;
    return bench_verdict::threshold_failed;
}

std::string sweep_criterion(const std::vector<threshold>& thresholds) {
    bool errors_judged = false;
    std::string limits;
    for (const auto& th : thresholds) {
        limits += (limits.empty() ? "" : ", ") + th.option();
        errors_judged = errors_judged || th.what == threshold::kind::error_rate;
    }
    std::string c = limits.empty() ? "no threshold given: " : limits + "; ";
    if (!errors_judged) c += "no error, ";
    return c + "not fallen behind, kept the rate (answers at " + short_number(100 * kept_up_share) + "% of it or more)";
}

sweep_result conclude_sweep(const sweep_plan& plan, std::vector<sweep_step> steps) {
    sweep_result r;
    r.plan = plan;
    r.steps = std::move(steps);
    r.knee = find_knee(r.steps);
    r.stopped_early = !r.steps.empty() && !r.steps.back().passed() && r.steps.size() < plan.rates().size();
    r.exit_status = sweep_exit_status(r.steps, r.knee);
    if (r.exit_status != 0) {
        if (r.steps.empty()) {
            r.reasons.push_back("the sweep ran no step");
        } else {
            const sweep_step& first = r.steps.front();
            r.reasons.push_back("no knee: the first step, " + short_number(first.offered) + " jobs/s, failed");
            for (const auto& why : first.verdict.reasons)
                r.reasons.push_back(short_number(first.offered) + " jobs/s: " + why);
        }
    }
    return r;
}

std::string sweep_table(const sweep_result& r, const bench_report& base, const std::vector<threshold>& thresholds) {
    std::string out;
    char line[512];
    std::string servers;
    for (const auto& a : base.settings.servers) servers += (servers.empty() ? "" : ",") + a.to_string();
    std::snprintf(
        line, sizeof line,
        "fflight bench: %s, rate sweep %s:%s:%s jobs/s (%s arrivals) over %zu connections, %s, %s%zu vertices "
        "x %zu lights, %.3g s a step\n",
        servers.c_str(), short_number(r.plan.from).c_str(), short_number(r.plan.to).c_str(),
        short_number(r.plan.step).c_str(), arrival_schedule::name(base.settings.arrival).c_str(),
        base.settings.connections, base.encoding.c_str(),
        base.classes.size() > 1 ? ("mixed jobs: " + std::to_string(base.classes.size()) + " classes, up to ").c_str()
                                : "",
        base.vertices, base.lights, r.plan.step_seconds);
    out += line;
    out += "  a step passes on: " + sweep_criterion(thresholds) + "\n";
    std::snprintf(line, sizeof line, "  %10s %10s %10s %10s %10s %10s %8s %6s  %s\n", "offered/s", "achieved/s",
                  "p50 ms", "p99 ms", "p99.9 ms", "max ms", "errors", "late", "verdict");
    out += line;
    for (const auto& s : r.steps) {
        std::snprintf(line, sizeof line, "  %10s %10.1f %10.3f %10.3f %10.3f %10.3f %8llu %6llu  %s\n",
                      short_number(s.offered).c_str(), s.achieved, s.p50_ms, s.p99_ms, s.p999_ms, s.max_ms,
                      static_cast<unsigned long long>(s.errors), static_cast<unsigned long long>(s.late),
                      s.passed() ? "pass" : "FAIL");
        out += line;
    }
    for (const auto& s : r.steps)
        if (!s.passed())
            for (const auto& why : s.verdict.reasons)
                out += "  " + short_number(s.offered) + " jobs/s failed: " + why + "\n";
    if (r.knee) {
        const sweep_step& k = r.steps[*r.knee];
        std::snprintf(line, sizeof line, "  knee: %s jobs/s (achieved %.1f jobs/s, p99 %.3f ms)",
                      short_number(k.offered).c_str(), k.achieved, k.p99_ms);
        out += line;
        if (*r.knee + 1 < r.steps.size())
            out += ", the highest rate that passed; the sweep stopped after " +
                   short_number(r.steps[*r.knee + 1].offered) + " jobs/s failed\n";
        else
            out += ": every step passed, the knee is at the top of the sweep or above it\n";
    } else {
        out += "  knee: none, the first step failed\n";
    }
    return out;
}

std::string sweep_json(const sweep_result& r, const bench_report& base, const std::vector<threshold>& thresholds) {
    using json = nlohmann::json;
    json steps = json::array();
    for (const auto& s : r.steps) {
        json step = json::parse(encode_bench_report(s.summary));
        step["offered_rate"] = s.offered;
        step["achieved_rate"] = s.achieved;
        step["passed"] = s.passed();
        step["kept_up"] = s.kept_up;
        steps.push_back(std::move(step));
    }
    json knee = nullptr;
    if (r.knee) {
        const sweep_step& k = r.steps[*r.knee];
        knee = {{"step", *r.knee},
                {"rate", k.offered},
                {"achieved_rate", k.achieved},
                {"p50_ms", k.p50_ms},
                {"p99_ms", k.p99_ms},
                {"p999_ms", k.p999_ms},
                {"top_of_sweep", *r.knee + 1 == r.steps.size()}};
    }
    json servers = json::array();
    for (const auto& a : base.settings.servers) servers.push_back(a.to_string());
    json limits = json::array();
    for (const auto& th : thresholds) limits.push_back({{"name", th.name()}, {"limit", th.limit}});
    const json report = {
        {"mode", "sweep"},
        {"servers", servers},
        {"connections", base.settings.connections},
        {"arrival", arrival_schedule::name(base.settings.arrival)},
        {"encoding", base.encoding},
        {"format", base.format},
        {"vertices", base.vertices},
        {"lights", base.lights},
        {"classes", base.classes.size() > 1 ? json(base.classes.size()) : json()},  // a mix: its number of classes
        {"sweep",
         {{"from", r.plan.from},
          {"to", r.plan.to},
          {"step", r.plan.step},
          {"step_seconds", r.plan.step_seconds},
          {"first_warmup_s", r.plan.first_warmup_s},
          {"warmup_s", r.plan.warmup_s}}},
        {"thresholds", limits},
        {"criterion", sweep_criterion(thresholds)},
        {"steps", steps},
        {"stopped_early", r.stopped_early},
        {"knee", knee},
        {"exit_status", r.exit_status},
        {"reasons", r.reasons}};
    return report.dump(2);
}

int run_sweep(const sweep_plan& plan, const bench_report& base, const std::vector<request_template>& requests,
              const std::function<std::size_t(std::uint64_t)>& class_of, const std::vector<threshold>& thresholds,
              bool json, bool live, const std::string& plot) {
    const std::vector<double> rates = plan.rates();
    std::vector<sweep_step> steps;
    for (std::size_t k = 0; k < rates.size(); ++k) {
        bench_report step = base;
        step.settings.rate = rates[k];
        step.settings.duration_s = plan.step_seconds;
        step.settings.warmup_s = k == 0 ? plan.first_warmup_s : plan.warmup_s;
        load_generator load(step.settings, requests, class_of);
        // Each step's start, as a run's (its --json report merges with fflight report like one).
        step.start_time = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count() +
                          step.settings.warmup_s;
        step.t = load.run(live);
        step.seconds = std::max(load.measured_seconds(), 0.0);
        step.cpu_cores = load.cpu_cores();
        sweep_step s = judge_step(rates[k], step.t, load.measured_seconds(), plan.step_seconds, thresholds);
        step.seconds = s.seconds;  // its jobs_per_s the achieved rate
        step.verdict = s.verdict;
        s.summary = step.summary();
        std::fprintf(stderr, "fflight bench: step %zu of %zu, %s jobs/s: achieved %.1f jobs/s, p99 %.3f ms: %s\n",
                     k + 1, rates.size(), short_number(rates[k]).c_str(), s.achieved, s.p99_ms,
                     s.passed() ? "passed" : "FAILED");
        const bool passed = s.passed();
        steps.push_back(std::move(s));
        if (!passed) break;  // the rates above would only load an overloaded server more
    }
    const sweep_result r = conclude_sweep(plan, std::move(steps));
    if (json)
        std::cout << sweep_json(r, base, thresholds) << "\n";
    else
        std::cout << sweep_table(r, base, thresholds);
    std::cout.flush();
    if (!plot.empty()) {
        std::vector<sweep_point> points;
        for (const auto& s : r.steps) points.push_back({s.offered, s.achieved, s.p50_ms, s.p99_ms});
        write_figure(plot, sweep_figure("fflight bench --rate-sweep " + short_number(plan.from) + ":" +
                                            short_number(plan.to) + ":" + short_number(plan.step),
                                        points, r.knee));
    }
    for (const auto& why : r.reasons) std::cerr << "fflight bench: " << why << "\n";
    return r.exit_status;
}

}  // namespace fflight::client
