// What every session shares: the handler, the configuration, the metrics,
// the pool that decodes and encodes big messages off the I/O threads, and
// the gate that stops late job completions from reaching a stopped server.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>

#include <boost/asio/thread_pool.hpp>

#include "config.hpp"
#include "fflight/request_handler.hpp"
#include "metrics.hpp"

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

struct server_context {
    request_handler& handler;
    const config& cfg;
    server::metrics& metrics;
    boost::asio::thread_pool& codec_pool;
    std::shared_ptr<completion_gate> gate = std::make_shared<completion_gate>();

    // Messages this big are decoded and encoded on codec_pool.
    static constexpr std::size_t offload_bytes = std::size_t{1} << 20;
    static constexpr std::size_t offload_vertices = std::size_t{1} << 15;
};

}  // namespace fflight::server
