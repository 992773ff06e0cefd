// What every session shares: the handler, the configuration, the metrics,
// the pool that decodes and encodes big messages off the I/O threads, and
// the gate that stops late job completions from reaching a stopped server.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <utility>

#include <boost/asio/thread_pool.hpp>

#include "config.hpp"
#include "fflight/request_handler.hpp"
#include "metrics.hpp"
#include "tls_context.hpp"

namespace fflight::server {

// Closed once the I/O threads are about to stop: completions that arrive
// later (a job still running past the grace period) are dropped.
class completion_gate {
  public:
    template <class F>
    bool run(F&& f) {
        std::lock_guard lock(mutex_);
        if (!open_) return false;
        f();
        return true;
    }
    void close() {
        std::lock_guard lock(mutex_);
        open_ = false;
    }

  private:
    std::mutex mutex_;
    bool open_ = true;
};

// Bytes of requests being received, across every connection
// (--max-receive-bytes): a message that would take more waits for none; it
// is answered `busy` and skipped, and the connection carries on.
class receive_budget {
  public:
    explicit receive_budget(std::size_t limit) : limit_(limit) {}

    bool try_reserve(std::size_t bytes) {
        std::size_t used = used_.load(std::memory_order_relaxed);
        do {
            if (bytes > limit_ - used) return false;  // used <= limit_ always
        } while (!used_.compare_exchange_weak(used, used + bytes, std::memory_order_relaxed));
        return true;
    }
    void release(std::size_t bytes) { used_.fetch_sub(bytes, std::memory_order_relaxed); }
    std::size_t used() const { return used_.load(std::memory_order_relaxed); }
    std::size_t limit() const { return limit_; }

  private:
    const std::size_t limit_;
    std::atomic<std::size_t> used_{0};
};

// A reservation of a receive_budget, given back when the lease is destroyed
// (a request's lease travels with it until its answer is written).
class budget_lease {
  public:
    budget_lease() = default;
    budget_lease(receive_budget& b, std::size_t bytes) : budget_(&b), bytes_(bytes) {}
    budget_lease(budget_lease&& o) noexcept : budget_(o.budget_), bytes_(std::exchange(o.bytes_, 0)) {}
    budget_lease& operator=(budget_lease&& o) noexcept {
        if (this != &o) {
            reset();
            budget_ = o.budget_;
            bytes_ = std::exchange(o.bytes_, 0);
        }
        return *this;
    }
    ~budget_lease() { reset(); }
    void reset() {
        if (budget_ && bytes_) budget_->release(bytes_);
        bytes_ = 0;
    }
    // Grows the reservation to `bytes`; false (unchanged) when the budget has no room.
    bool grow_to(receive_budget& b, std::size_t bytes) {
        budget_ = &b;
        if (bytes <= bytes_) return true;
        if (!b.try_reserve(bytes - bytes_)) return false;
        bytes_ = bytes;
        return true;
    }
    std::size_t bytes() const { return bytes_; }

  private:
    receive_budget* budget_ = nullptr;
    std::size_t bytes_ = 0;
};

struct server_context {
    request_handler& handler;
    const config& cfg;
    server::metrics& metrics;
    boost::asio::thread_pool& codec_pool;
    receive_budget& receiving;
    std::shared_ptr<completion_gate> gate = std::make_shared<completion_gate>();
    std::shared_ptr<tls_counters> tls = std::make_shared<tls_counters>();
};

}  // namespace fflight::server
