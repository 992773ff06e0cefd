// The metrics' updates, their Prometheus text (text format 0.0.4) and the
// `stats` snapshot.
#include "metrics.hpp"

#include <charconv>
#include <cmath>

#include "fflight/request_handler.hpp"
#include "fflight/version.hpp"

namespace fflight::server {

namespace {

// The shortest text that reads back as `v` (0.00005, not 5.0000000000000002e-05).
std::string number(double v) {
    if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
    if (std::isnan(v)) return "NaN";
    char buf[32];
    const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, ec == std::errc{} ? end : buf);
}

std::vector<double> time_buckets() {
    return {0.00005, 0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
            0.05,    0.1,    0.25,    0.5,    1,     2.5,    5,     10,   30};
}

// "ok", then the codes' own names.
std::string_view outcome_name(std::size_t index) { return index == 0 ? "ok" : to_string(all_error_codes[index - 1]); }

std::size_t outcome_index(bool ok, error_code code) { return ok ? 0 : 1 + static_cast<std::size_t>(code); }

}  // namespace

histogram::histogram(std::vector<double> upper_bounds)
    : bounds_(std::move(upper_bounds)), buckets_(new std::atomic<std::uint64_t>[bounds_.size() + 1]) {
    for (std::size_t i = 0; i <= bounds_.size(); ++i) buckets_[i].store(0);
}

void histogram::observe(double value) {
    std::size_t i = 0;
    while (i < bounds_.size() && value > bounds_[i]) ++i;
    buckets_[i].fetch_add(1, std::memory_order_relaxed);
    count_.fetch_add(1, std::memory_order_relaxed);
    sum_micro_.fetch_add(static_cast<std::uint64_t>(std::max(0.0, value) * 1e6 + 0.5), std::memory_order_relaxed);
}

double histogram::sum() const { return static_cast<double>(sum_micro_.load(std::memory_order_relaxed)) / 1e6; }

void histogram::render(std::string& out, const std::string& name, const std::string& help) const {
    out += "# HELP " + name + " " + help + "\n# TYPE " + name + " histogram\n";
    render_samples(out, name, "");
}

void histogram::render_samples(std::string& out, const std::string& name, const std::string& label) const {
    std::uint64_t cumulative = 0;
    for (std::size_t i = 0; i <= bounds_.size(); ++i) {
        cumulative += buckets_[i].load(std::memory_order_relaxed);
        const std::string le = i < bounds_.size() ? number(bounds_[i]) : "+Inf";
        out += name + "_bucket{" + (label.empty() ? "" : label + ",") + "le=\"" + le + "\"} " +
               std::to_string(cumulative) + "\n";
    }
    const std::string labels = label.empty() ? "" : "{" + label + "}";
    out += name + "_sum" + labels + " " + number(sum()) + "\n";
    out += name + "_count" + labels + " " + std::to_string(count()) + "\n";
}

metrics::metrics()
    : queue_seconds_(time_buckets()),
      compute_seconds_(time_buckets()),
      request_seconds_(time_buckets()),
      batch_size_({1, 2, 4, 8, 16, 32, 64, 128, 256}),
      priority_queue_seconds_{histogram(time_buckets()), histogram(time_buckets()), histogram(time_buckets())},
      job_slices_({1, 2, 4, 8, 16, 32, 64, 128, 256, 512}) {}

void metrics::record(op_kind op, bool ok, error_code code, double total_seconds) {
    requests_[static_cast<std::size_t>(op) * outcome_count + outcome_index(ok, code)].fetch_add(
        1, std::memory_order_relaxed);
    request_seconds_.observe(total_seconds);
}

void metrics::record_job(std::size_t vertices, const job_stats& stats) {
    jobs_.fetch_add(1, std::memory_order_relaxed);
    vertices_.fetch_add(vertices, std::memory_order_relaxed);
    queue_seconds_.observe(static_cast<double>(stats.queue_us) / 1e6);
    compute_seconds_.observe(static_cast<double>(stats.compute_us) / 1e6);
    batch_size_.observe(static_cast<double>(stats.batch_size));
    priority_queue_seconds_.at(static_cast<std::size_t>(stats.priority))
        .observe(static_cast<double>(stats.queue_us) / 1e6);
    job_slices_.observe(static_cast<double>(stats.slices));
}

void metrics::connection_opened() {
    open_connections_.fetch_add(1, std::memory_order_relaxed);
    total_connections_.fetch_add(1, std::memory_order_relaxed);
}

std::string metrics::prometheus_text() const {
    std::string out;
    out +=
        "# HELP fflight_requests_total Requests answered, by op and outcome (ok or the error code).\n"
        "# TYPE fflight_requests_total counter\n";
    for (std::size_t op = 0; op < op_count; ++op) {
        for (std::size_t o = 0; o < outcome_count; ++o) {
            out += "fflight_requests_total{op=\"" + std::string(to_string(static_cast<op_kind>(op))) + "\",outcome=\"" +
                   std::string(outcome_name(o)) + "\"} " +
                   std::to_string(requests_[op * outcome_count + o].load(std::memory_order_relaxed)) + "\n";
        }
    }
    auto counter = [&](const char* name, const char* help, std::uint64_t v) {
        out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " counter\n" + name + " " +
               std::to_string(v) + "\n";
    };
    auto gauge = [&](const std::string& name, const std::string& help, double v) {
        out += "# HELP " + name + " " + help + "\n# TYPE " + name + " gauge\n" + name + " " + number(v) + "\n";
    };
    counter("fflight_jobs_total", "Lighting jobs computed.", jobs_.load());
    counter("fflight_vertices_total", "Vertices lit.", vertices_.load());
    counter("fflight_received_bytes_total", "Bytes received from clients.", bytes_in_.load());
    counter("fflight_sent_bytes_total", "Bytes sent to clients.", bytes_out_.load());
    counter("fflight_connections_total", "Connections accepted.", total_connections_.load());
    counter("fflight_refused_connections_total", "Connections refused at the connection limit.",
            refused_connections_.load());
    gauge("fflight_open_connections", "Connections open now.", static_cast<double>(open_connections_.load()));
    if (gauges_) {
        for (const auto& g : gauges_()) gauge("fflight_" + g.name, g.help, g.value);
    }
    out +=
        "# HELP fflight_build_info The version of fflightd, as its label (always 1).\n"
        "# TYPE fflight_build_info gauge\n"
        "fflight_build_info{version=\"" +
        std::string(build_version) + "\"} 1\n";
    queue_seconds_.render(out, "fflight_queue_seconds", "Time jobs waited for a device.");
    compute_seconds_.render(out, "fflight_compute_seconds", "Time of the launches jobs ran in.");
    request_seconds_.render(out, "fflight_request_seconds", "Time from a request's arrival to its response.");
    batch_size_.render(out, "fflight_batch_size", "Jobs per launch, per job.");
    out +=
        "# HELP fflight_priority_queue_seconds Time jobs waited for a device, by their priority.\n"
        "# TYPE fflight_priority_queue_seconds histogram\n";
    const char* priorities[] = {"high", "normal", "low"};
    for (std::size_t p = 0; p < priority_queue_seconds_.size(); ++p) {
        priority_queue_seconds_[p].render_samples(out, "fflight_priority_queue_seconds",
                                                  std::string("priority=\"") + priorities[p] + "\"");
    }
    job_slices_.render(out, "fflight_job_slices", "Launches per job: 1, or a large job's slices (--slice-vertices).");
    return out;
}

stats_snapshot metrics::snapshot() const {
    stats_snapshot s;
    std::uint64_t ok = 0, failed = 0;
    for (std::size_t i = 0; i < requests_.size(); ++i) {
        (i % outcome_count == 0 ? ok : failed) += requests_[i].load(std::memory_order_relaxed);
    }
    s.values = {
        {"requests_ok", static_cast<double>(ok)},
        {"requests_failed", static_cast<double>(failed)},
        {"jobs", static_cast<double>(jobs_.load())},
        {"vertices", static_cast<double>(vertices_.load())},
        {"bytes_in", static_cast<double>(bytes_in_.load())},
        {"bytes_out", static_cast<double>(bytes_out_.load())},
        {"open_connections", static_cast<double>(open_connections_.load())},
        {"connections_total", static_cast<double>(total_connections_.load())},
        {"mean_queue_us",
         queue_seconds_.count() ? queue_seconds_.sum() / static_cast<double>(queue_seconds_.count()) * 1e6 : 0.0},
        {"mean_compute_us",
         compute_seconds_.count() ? compute_seconds_.sum() / static_cast<double>(compute_seconds_.count()) * 1e6 : 0.0},
        {"mean_batch_size", batch_size_.count() ? batch_size_.sum() / static_cast<double>(batch_size_.count()) : 0.0}};
    if (gauges_) {
        for (const auto& g : gauges_()) s.values.emplace_back(g.name, g.value);
    }
    return s;
}

void attach_metrics(metrics& m, request_handler& handler, gauge_source extra) {
    m.set_gauge_source([&handler, extra = std::move(extra)] {
        auto& d = handler.jobs();
        std::vector<gauge_reading> g = {
            {"queue_depth", "Jobs waiting for a device (--max-queue).", static_cast<double>(d.queued_jobs())},
            {"pending_vertices", "Vertices of the jobs queued or running (--max-pending-vertices).",
             static_cast<double>(d.pending_vertices())},
            {"ready", "1 while the server takes jobs, 0 while it starts or drains.",
             handler.health().ready ? 1.0 : 0.0}};
        const dispatch_counters c = d.counters();
        g.push_back({"jobs_expired",
                     "Jobs answered deadline_exceeded so far (not computed, or stopped between slices).",
                     static_cast<double>(c.expired)});
        g.push_back({"jobs_cancelled",
                     "Jobs of closed connections dropped from the queue or stopped between slices so far.",
                     static_cast<double>(c.cancelled)});
        g.push_back({"slices", "Slices of large jobs run so far (--slice-vertices).", static_cast<double>(c.slices)});
        if (extra) {
            for (auto& e : extra()) g.push_back(std::move(e));
        }
        return g;
    });
    handler.set_stats_source([&m] { return m.snapshot(); });
}

}  // namespace fflight::server
