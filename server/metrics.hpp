// The server's counters, gauges and histograms, lock-free to update from
// any thread, rendered in Prometheus' text format for /metrics and as a
// snapshot for the `stats` op.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "fflight/error.hpp"
#include "fflight/protocol.hpp"

namespace fflight {
class request_handler;
}

namespace fflight::server {

// A histogram with fixed upper bounds (Prometheus "le" buckets).
class histogram {
  public:
    explicit histogram(std::vector<double> upper_bounds);
    void observe(double value);
    void render(std::string& out, const std::string& name, const std::string& help) const;
    // Its samples alone, each with `label` (`priority="high"`) before `le`: one
    // member of a family whose HELP and TYPE were written already.
    void render_samples(std::string& out, const std::string& name, const std::string& label) const;
    std::uint64_t count() const { return count_.load(std::memory_order_relaxed); }
    double sum() const;

  private:
    std::vector<double> bounds_;
    std::unique_ptr<std::atomic<std::uint64_t>[]> buckets_;  // one per bound, plus +Inf
    std::atomic<std::uint64_t> count_{0};
    std::atomic<std::uint64_t> sum_micro_{0};  // sum in millionths, to stay integral
};

// A gauge read at render time, with its help for /metrics.
struct gauge_reading {
    std::string name;  // without the fflight_ prefix: "queue_depth"
    std::string help;
    double value = 0;
};
using gauge_source = std::function<std::vector<gauge_reading>()>;

class metrics {
  public:
    metrics();

    // One answered request: its op, outcome, and the times it took.
    void record(op_kind op, bool ok, error_code code, double total_seconds);
    void record_job(std::size_t vertices, const job_stats& stats);
    void add_bytes_in(std::size_t n) { bytes_in_.fetch_add(n, std::memory_order_relaxed); }
    void add_bytes_out(std::size_t n) { bytes_out_.fetch_add(n, std::memory_order_relaxed); }
    void connection_opened();
    void connection_closed() { open_connections_.fetch_sub(1, std::memory_order_relaxed); }
    void connection_refused() { refused_connections_.fetch_add(1, std::memory_order_relaxed); }

    // Gauges read at render time (queue depth, readiness, ...).
    void set_gauge_source(gauge_source source) { gauges_ = std::move(source); }

    std::string prometheus_text() const;
    stats_snapshot snapshot() const;

  private:
    static constexpr std::size_t op_count = op_kind_count;
    static constexpr std::size_t outcome_count = 1 + error_code_count;  // ok, then each error code
    std::array<std::atomic<std::uint64_t>, op_count * outcome_count> requests_{};
    std::atomic<std::uint64_t> vertices_{0}, jobs_{0};
    std::atomic<std::uint64_t> bytes_in_{0}, bytes_out_{0};
    std::atomic<std::int64_t> open_connections_{0};
    std::atomic<std::uint64_t> total_connections_{0}, refused_connections_{0};
    histogram queue_seconds_, compute_seconds_, request_seconds_, batch_size_;
    std::array<histogram, 3> priority_queue_seconds_;  // by job_priority: high, normal, low
    histogram job_slices_;
    gauge_source gauges_;
};

// Makes `m` the handler's `stats` source, with the gauges every transport
// has (queue depth, pending vertices, readiness) and the transport's own
// `extra` ones. `m` must outlive its use by the handler.
void attach_metrics(metrics& m, request_handler& handler, gauge_source extra = {});

}  // namespace fflight::server
