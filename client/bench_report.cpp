// bench_report: the numbers of a run, printed as text or handed to the
// codec as a bench_summary.
#include "bench_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>

#include "hdr_log.hpp"

namespace fflight::client {

namespace {

double ms(std::uint64_t ns) { return static_cast<double>(ns) / 1e6; }

latency_summary latency_of(const histogram& x) {
    return {ms(x.min()), ms(x.percentile(50)), ms(x.percentile(90)), ms(x.percentile(99)), ms(x.percentile(99.9)),
            ms(x.max()), x.mean() / 1e6};
}

// `amount` per measured second: 0 of nothing; not a number (JSON's null) when there is an amount
// but no measured time to divide it by (bytes sent to a server that never answered).
double per_second(double amount, double seconds) {
    if (amount == 0) return 0;
    return seconds > 0 ? amount / seconds : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

std::vector<bench_class_summary> bench_report::class_summaries() const {
    std::vector<bench_class_summary> out;
    for (std::size_t k = 0; k < t.classes.size(); ++k) {
        const class_tally& c = t.classes[k];
        bench_class_summary b;
        const job_class of = k < classes.size() ? classes[k] : job_class{vertices, lights, 1.0};
        b.vertices = of.vertices;
        b.lights = of.lights;
        b.weight = of.weight;
        b.jobs = c.jobs;
        b.jobs_per_s = per_second(static_cast<double>(c.jobs), seconds);
        b.p50_ms = ms(c.corrected.percentile(50));
        b.p99_ms = ms(c.corrected.percentile(99));
        b.max_ms = ms(c.corrected.max());
        b.errors = c.errors;
        out.push_back(b);
    }
    return out;
}

double bench_report::measured_vertices() const {
    // One job size (no mix, or a merged report, whose tally has no classes): every job is `vertices`.
    if (classes.empty() || t.classes.size() != classes.size())
        return static_cast<double>(t.jobs) * static_cast<double>(vertices);
    double n = 0;
    for (std::size_t k = 0; k < classes.size(); ++k)
        n += static_cast<double>(t.classes[k].jobs) * static_cast<double>(classes[k].vertices);
    return n;
}

double bench_report::measured_vertex_lights() const {
    if (classes.empty() || t.classes.size() != classes.size())
        return static_cast<double>(t.jobs) * static_cast<double>(vertices) * static_cast<double>(lights);
    double n = 0;
    for (std::size_t k = 0; k < classes.size(); ++k)
        n += static_cast<double>(t.classes[k].jobs) * static_cast<double>(classes[k].vertices) *
             static_cast<double>(classes[k].lights);
    return n;
}

bench_summary bench_report::summary() const {
    const double jobs_per_s = per_second(static_cast<double>(t.jobs), seconds);
    const double n_ok = std::max<double>(1.0, static_cast<double>(t.jobs));
    bench_summary r;
    for (const auto& a : settings.servers) r.servers.push_back(a.to_string());
    r.open_loop = settings.open_loop;
    r.rate = settings.rate;
    r.connections = settings.connections;
    r.encoding = encoding;
    r.format = format;
    r.vertices = vertices;
    r.lights = lights;
    r.seconds = seconds;
    r.jobs = t.jobs;
    r.jobs_per_s = jobs_per_s;
    r.vertices_per_s = per_second(measured_vertices(), seconds);
    r.vertex_lights_per_s = per_second(measured_vertex_lights(), seconds);
    r.mb_per_s_out = per_second(static_cast<double>(t.bytes_out), seconds) / 1e6;
    r.mb_per_s_in = per_second(static_cast<double>(t.bytes_in), seconds) / 1e6;
    r.latency_ms = latency_of(t.corrected);
    r.latency_uncorrected_ms = latency_of(t.uncorrected);
    r.errors = t.errors;
    r.reconnects = t.reconnects;
    r.drained = t.drained;
    r.resent = t.resent;
    r.interrupted = t.interrupted;
    r.server_mean_queue_us = t.queue_us / n_ok;
    r.server_mean_compute_us = t.compute_us / n_ok;
    r.server_mean_batch = t.batch / n_ok;
    r.client_cpu_cores = cpu_cores;
    r.arrival = settings.open_loop ? arrival_schedule::name(settings.arrival) : "";
    r.seed = settings.seed;
    r.warmup_jobs = t.warmup_jobs;
    r.warmup_errors = t.warmup_errors;
    r.late_after_ms = static_cast<double>(tally::late_after.count());
    r.sent = t.sent;
    r.sent_late = t.sent_late;
    r.send_lateness_p99_ms = ms(t.send_lateness.percentile(99));
    r.send_lateness_max_ms = ms(t.send_lateness.max());
    r.fell_behind = t.fell_behind();
    for (const auto& c : verdict.checks)
        r.thresholds.push_back({c.limit.name(), c.limit.what == threshold::kind::latency ? "ms" : "", c.limit.limit,
                                c.measured, c.passed});
    r.intervals = t.intervals;
    r.classes = class_summaries();
    r.exit_status = verdict.exit_status;
    r.reasons = verdict.reasons;
    r.start_unix_s = start_time;
    const std::pair<const char*, const histogram*> tagged[] = {
        {"corrected", &t.corrected}, {"uncorrected", &t.uncorrected}, {"send_lateness", &t.send_lateness}};
    for (const auto& [tag, h] : tagged) {
        const packed_histogram p = packed_histogram::pack(*h);
        r.histograms[tag] = {p.encoded, p.count, p.min, p.max, p.sum};
    }
    return r;
}

void bench_report::print_json() const { std::cout << encode_bench_report(summary()) << "\n"; }

void bench_report::print_text() const {
    const double jobs_per_s = per_second(static_cast<double>(t.jobs), seconds);
    const double n_ok = std::max<double>(1.0, static_cast<double>(t.jobs));
    const std::uint64_t errors = t.error_count();
    const histogram& h = t.corrected;
    const histogram& u = t.uncorrected;
    std::string servers;
    for (const auto& a : settings.servers) servers += (servers.empty() ? "" : ",") + a.to_string();
    std::string sizes = std::to_string(vertices) + " vertices x " + std::to_string(lights) + " lights";
    if (classes.size() > 1)
        sizes = "mixed jobs: " + std::to_string(classes.size()) + " classes of vertices x lights (seed " +
                std::to_string(settings.seed) + ")";
    std::printf("fflight bench: %s, %s, %s, %s\n", servers.c_str(),
                settings.open_loop
                    ? ("open loop at " + std::to_string(static_cast<long long>(settings.rate)) + " jobs/s" +
                       (settings.arrival == arrival_schedule::kind::poisson
                            ? " (poisson arrivals, seed " + std::to_string(settings.seed) + ")"
                            : "") +
                       " over " + std::to_string(settings.connections) + " connections")
                          .c_str()
                    : ("closed loop, concurrency " + std::to_string(settings.connections)).c_str(),
                encoding.c_str(), sizes.c_str());
    char warmup[64];
    if (settings.warmup_requests)
        std::snprintf(warmup, sizeof warmup, "%llu warm-up jobs",
                      static_cast<unsigned long long>(settings.warmup_requests));
    else
        std::snprintf(warmup, sizeof warmup, "%.1f s warm-up", settings.warmup_s);
    std::printf("  %.1f s measured after %s%s: %llu jobs, %llu errors, %llu reconnects\n", seconds, warmup,
                t.interrupted ? " (interrupted)" : "", static_cast<unsigned long long>(t.jobs),
                static_cast<unsigned long long>(errors), static_cast<unsigned long long>(t.reconnects));
    for (const auto& [code, n] : t.errors)
        std::printf("    %s: %llu\n", code.c_str(), static_cast<unsigned long long>(n));
    if (t.drained > 0)
        std::printf(
            "  %llu connections told the server was draining, reopened; %llu jobs sent again "
            "(not computed there)\n",
            static_cast<unsigned long long>(t.drained), static_cast<unsigned long long>(t.resent));
    std::uint64_t warmup_errors = 0;
    for (const auto& [code, n] : t.warmup_errors) warmup_errors += n;
    if (warmup_errors > 0) {
        std::printf("  warm-up (not measured): %llu jobs, %llu errors\n",
                    static_cast<unsigned long long>(t.warmup_jobs), static_cast<unsigned long long>(warmup_errors));
        for (const auto& [code, n] : t.warmup_errors)
            std::printf("    %s: %llu\n", code.c_str(), static_cast<unsigned long long>(n));
    }
    if (seconds > 0) {
        std::printf("  throughput: %.0f jobs/s, %.2f M vertices/s, %.1f M vertex-lights/s\n", jobs_per_s,
                    measured_vertices() / seconds / 1e6, measured_vertex_lights() / seconds / 1e6);
        // Goodput: the jobs answered ok per second (all the throughput above counts); the busy
        // answers (refused at once, with a retry hint) apart from the other errors.
        const auto busy = t.errors.find("busy");
        const std::uint64_t n_busy = busy == t.errors.end() ? 0 : busy->second;
        std::printf("  goodput: %.0f jobs answered ok/s; %llu busy, %llu other errors\n", jobs_per_s,
                    static_cast<unsigned long long>(n_busy), static_cast<unsigned long long>(errors - n_busy));
        std::printf("  wire: %.1f MB/s out, %.1f MB/s in\n", static_cast<double>(t.bytes_out) / seconds / 1e6,
                    static_cast<double>(t.bytes_in) / seconds / 1e6);
        if (t.handshakes.count() > 0) {
            std::printf(
                "  TLS handshakes: %llu (warm-up too), mean %.3f ms, p99 %.3f ms; %llu reconnects by "
                "--reconnect-every\n",
                static_cast<unsigned long long>(t.handshakes.count()), t.handshakes.mean() / 1e6,
                static_cast<double>(t.handshakes.percentile(99)) / 1e6,
                static_cast<unsigned long long>(t.planned_reconnects));
        } else if (t.planned_reconnects > 0) {
            std::printf("  %llu reconnects by --reconnect-every\n",
                        static_cast<unsigned long long>(t.planned_reconnects));
        }
    } else {
        // No answer in the measured time: no time to divide by (bytes sent to a server that never
        // answered are not a rate).
        std::printf("  throughput and wire: nothing measured (no answer in the measured time)\n");
    }
    if (classes.size() > 1) {
        std::printf("  by class (vertices x lights, share of the jobs drawn):\n");
        for (const auto& c : class_summaries()) {
            std::printf(
                "    %zu x %zu (%.1f%%): %llu jobs, %.0f jobs/s, p50 %.3f ms, p99 %.3f ms, max %.3f ms, %llu errors\n",
                c.vertices, c.lights, 100.0 * c.weight, static_cast<unsigned long long>(c.jobs),
                std::isnan(c.jobs_per_s) ? 0.0 : c.jobs_per_s, c.p50_ms, c.p99_ms, c.max_ms,
                static_cast<unsigned long long>([&] {
                    std::uint64_t n = 0;
                    for (const auto& [code, k] : c.errors) n += k;
                    return n;
                }()));
        }
    }
    std::printf("  latency ms%s: min %.3f  p50 %.3f  p90 %.3f  p99 %.3f  p99.9 %.3f  max %.3f\n",
                settings.open_loop ? " (from each job's due time)" : "", ms(h.min()), ms(h.percentile(50)),
                ms(h.percentile(90)), ms(h.percentile(99)), ms(h.percentile(99.9)), ms(h.max()));
    if (settings.open_loop) {
        std::printf(
            "  latency ms (uncorrected, from the actual send): min %.3f  p50 %.3f  p90 %.3f  "
            "p99 %.3f  "
            "p99.9 %.3f  max %.3f\n",
            ms(u.min()), ms(u.percentile(50)), ms(u.percentile(90)), ms(u.percentile(99)), ms(u.percentile(99.9)),
            ms(u.max()));
    }
    if (settings.open_loop) {
        const histogram& l = t.send_lateness;
        std::printf(
            "  sent late (over %lld ms after due): %llu of %llu jobs, send lateness p99 %.3f ms, max %.3f ms%s\n",
            static_cast<long long>(tally::late_after.count()), static_cast<unsigned long long>(t.sent_late),
            static_cast<unsigned long long>(t.sent), ms(l.percentile(99)), ms(l.max()),
            t.fell_behind() ? ": FELL BEHIND its rate" : "");
    }
    std::printf("  server: mean queue %.0f us, mean compute %.0f us, mean batch %.1f jobs\n", t.queue_us / n_ok,
                t.compute_us / n_ok, t.batch / n_ok);
    std::printf("  client: %.2f cores of CPU\n", cpu_cores);
    for (const auto& c : verdict.checks) {
        const bool ms_unit = c.limit.what == threshold::kind::latency;
        char measured[64] = "nothing measured";
        if (!std::isnan(c.measured))
            std::snprintf(measured, sizeof measured, "%.6g%s", c.measured, ms_unit ? " ms" : "");
        std::printf("  threshold %s: %s %s, limit %.6g%s: %s\n", c.limit.option().c_str(), c.limit.name().c_str(),
                    measured, c.limit.limit, ms_unit ? " ms" : "", c.passed ? "passed" : "FAILED");
    }
}

}  // namespace fflight::client
