// Every option of fflightd: its flag, its environment variable, its default
// and its help, from one table in config.cpp (--help is generated from it).
// The server's limits, timeouts and tuning constants are fields here.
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

// One row of the options table, as --help shows it.
struct option_description {
    std::string flag;           // "--read-timeout"
    std::string env;            // "FFLIGHT_READ_TIMEOUT"
    std::string value_name;     // "DURATION", "SIZE", ...; empty for a switch
    std::string help;           // without the default
    std::string default_value;  // the default config's value, as the option would be written
};

struct config {
    using duration = std::chrono::milliseconds;

    bool stdio = false;
    endpoint listen{"127.0.0.1", 7878};
    std::optional<endpoint> metrics_listen;
    std::string device = "opencl";  // or "reference"
    opencl_options opencl;
    std::size_t io_threads = 0;     // 0: one per core
    std::size_t codec_threads = 2;  // decode and encode big messages off the I/O threads

    // Limits.
    std::size_t max_message_bytes = std::size_t{512} << 20;
    std::size_t max_receive_bytes = std::size_t{2} << 30;  // requests being received or waiting, all connections
    // Freed buffers kept for reuse: fresh memory is slow to touch (host_buffer.cpp).
    std::size_t buffer_pool_bytes = std::size_t{2} << 30;
    decode_limits decode{std::size_t{1} << 24, 4096, nullptr};  // vertices, lights per job; no token
    std::size_t max_connections = 1024;
    std::size_t max_in_flight = 16;  // requests per connection
    dispatch_limits dispatch;
    std::chrono::milliseconds default_deadline{0};  // of jobs without deadline_ms; 0: none
    // File descriptors kept back from --max-connections for OpenCL, the
    // listeners, metrics and refusals in progress.
    std::size_t descriptor_reserve = 64;

    // Sessions.
    std::size_t receive_buffer_bytes = std::size_t{64} << 10;  // a connection's first receive buffer
    std::size_t max_id_envelope_bytes = std::size_t{1} << 20;  // read of an oversized frame's envelope, for its id
    std::size_t offload_bytes = std::size_t{1} << 20;          // messages this big are decoded on the codec pool
    std::size_t offload_vertices = std::size_t{1} << 15;       // answers this big are encoded on the codec pool

    // Timeouts.
    duration read_timeout = std::chrono::seconds(30);   // a started message must arrive whole within this
    duration idle_timeout = std::chrono::seconds(60);   // a connection with nothing in flight is closed after this
    duration write_timeout = std::chrono::seconds(30);  // a response must be taken by the client within this
    duration grace_period = std::chrono::seconds(30);   // on SIGTERM, accepted jobs have this long to finish
    // At the drain's end, how long a connection may take to answer what its
    // client had sent by then (session::finish).
    duration finish_timeout = std::chrono::seconds(5);
    duration drain_poll = std::chrono::milliseconds(20);  // how often the drain looks for work left
    duration linger_timeout = std::chrono::seconds(2);    // reading what a closed connection's client still sends
    duration refuse_timeout = std::chrono::seconds(2);    // writing the `busy` line past --max-connections
    duration accept_retry_delay = std::chrono::milliseconds(100);  // after a failed accept (out of descriptors)
    duration metrics_timeout = std::chrono::seconds(10);           // an HTTP request and its response
    std::size_t metrics_max_request_bytes = 8192;                  // an HTTP request's header, and its body

    std::string token_file;  // empty: no token required (decode.token holds the token)

    // TLS on the job port (tls_context.hpp): on when tls_cert is set.
    std::string tls_cert;       // PEM, the server's certificate and its chain
    std::string tls_key;        // PEM, its private key (mode 0600 or stricter)
    std::string tls_client_ca;  // PEM: client certificates are required and verified against it (mutual TLS)
    std::vector<std::string> tls_allowed_subjects;  // with tls_client_ca: CN or DNS subjectAltName, one must match
    std::string tls_min_version = "1.2";            // or "1.3"
    duration tls_handshake_timeout = std::chrono::seconds(10);
    bool tls() const { return !tls_cert.empty(); }

    bool log_requests = false;
    bool verbose = false;

    // Flags override the environment, which overrides the defaults. Throws
    // std::invalid_argument with a message naming the option.
    static config parse(int argc, char** argv);
    static std::string help();
    // The options table, in --help's order (--help and --version aside).
    static std::vector<option_description> describe();
    // The text of `flag`'s value in `c`, as it would be written on the command
    // line (what describe() shows for the defaults); throws for an unknown flag.
    static std::string value_of(const config& c, const std::string& flag);
};

}  // namespace fflight::server
