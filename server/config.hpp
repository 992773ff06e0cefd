// Every option of fflightd: its flag, its environment variable, its default.
// Limits and timeouts live here and nowhere else.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "fflight/dispatcher.hpp"
#include "fflight/job_codec.hpp"
#include "fflight/opencl_engine.hpp"

namespace fflight::server {

struct endpoint {
    std::string host;
    std::uint16_t port = 0;
    std::uint16_t last_port = 0;  // HOST:PORT-LAST: the first free port of the range
    std::string to_string() const;
    static endpoint parse(const std::string& text, const std::string& option);
};

struct config {
    bool stdio = false;
    endpoint listen{"127.0.0.1", 7878};
    std::optional<endpoint> metrics_listen;
    std::string device = "opencl";  // or "reference"
    opencl_options opencl;
    std::size_t io_threads = 0;  // 0: one per core

    // Limits.
    std::size_t max_message_bytes = std::size_t{512} << 20;
    std::size_t max_receive_bytes = std::size_t{2} << 30;  // requests being received or waiting, all connections
    // Freed buffers kept for reuse: fresh memory is slow to touch (host_buffer.cpp).
    std::size_t buffer_pool_bytes = std::size_t{2} << 30;
    decode_limits decode{std::size_t{1} << 24, 4096, nullptr};  // vertices, lights per job; no token
    std::size_t max_connections = 1024;
    std::size_t max_in_flight = 16;  // requests per connection
    dispatch_limits dispatch;

    // Timeouts.
    std::chrono::seconds read_timeout{30};   // a started message must arrive whole within this
    std::chrono::seconds idle_timeout{60};   // a connection with nothing in flight is closed after this
    std::chrono::seconds write_timeout{30};  // a response must be taken by the client within this
    std::chrono::seconds grace_period{30};   // on SIGTERM, accepted jobs have this long to finish

    std::string token_file;  // empty: no token required (decode.token holds the token)

    bool log_requests = false;
    bool verbose = false;

    // Flags override the environment, which overrides the defaults. Throws
    // std::invalid_argument with a message naming the option.
    static config parse(int argc, char** argv);
    static std::string help();
};

}  // namespace fflight::server
