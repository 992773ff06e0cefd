// Request in, response out, with no transport: decoding errors, limits,
// health, info and stats answered at once, light jobs through the
// dispatcher. The one place where exceptions become protocol errors.
// Shared by `fflightd --stdio`, the TCP sessions and the tests.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string_view>

#include "fflight/dispatcher.hpp"
#include "fflight/job_codec.hpp"
#include "fflight/protocol.hpp"

namespace fflight {

enum class service_state { starting, ready, draining };

// How a transport hands a request over.
struct delivery {
    // padded: json_padding readable bytes follow the text, so simdjson reads
    // it in place (plain text is copied first).
    enum class text { plain, padded };
    // while_ready: read whole while state() was ready, so a drain begun
    // since (the request waited for a decoder thread) does not refuse it.
    enum class arrival { now, while_ready };

    text holding = text::plain;
    arrival received = arrival::now;
    // When the transport read the request (a job's deadline runs from
    // there; from the handler's call when unset), and who sent it (see
    // request::owner).
    std::optional<std::chrono::steady_clock::time_point> read_at{};
    std::uint64_t owner = 0;
};

class request_handler {
  public:
    // Called exactly once per request: at once, or on a worker thread when
    // its job completes.
    using reply = std::function<void(response&&)>;

    request_handler(dispatcher& d, decode_limits limits, server_info info);

    void handle_json(std::string_view text, delivery how, reply done);
    void handle_binary(std::string_view envelope, mesh m, reply done, delivery how = {});
    void handle(request&& r, reply done);

    // An error response for a request that could not be read at all.
    static response failure(std::string id, const error& e, op_kind op = op_kind::unknown) {
        return response::failure(std::move(id), op, e);
    }

    void set_state(service_state s) { state_.store(s); }
    service_state state() const { return state_.load(); }
    health_status health() const;
    void set_stats_source(std::function<stats_snapshot()> source) { stats_source_ = std::move(source); }
    // The deadline of jobs that name none (--default-deadline); none: no deadline.
    void set_default_deadline(std::optional<std::chrono::microseconds> d) { default_deadline_ = d; }
    std::optional<std::chrono::microseconds> default_deadline() const { return default_deadline_; }

    const decode_limits& limits() const { return limits_; }
    const server_info& info() const { return info_; }
    fflight::dispatcher& jobs() { return dispatcher_; }

  private:
    void run_light(request&& r, reply done);

    fflight::dispatcher& dispatcher_;
    decode_limits limits_;
    server_info info_;
    std::atomic<service_state> state_{service_state::starting};
    std::function<stats_snapshot()> stats_source_;
    std::optional<std::chrono::microseconds> default_deadline_;
};

}  // namespace fflight
