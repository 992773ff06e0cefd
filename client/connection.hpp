// A blocking connection to fflightd, for the client's one-shot commands and
// the tests: send a request in either encoding, read one response (JSON line
// or binary frame) with a deadline. The load generator has its own
// asynchronous loop (load_generator).
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "fflight/job_codec.hpp"
#include "tls_client.hpp"

namespace fflight::client {

struct server_address {
    std::string host = "127.0.0.1";
    std::uint16_t port = 7878;

    // "HOST:PORT", "[v6]:PORT" or ":PORT"; throws std::invalid_argument (for a list, "a:1,b:2", too).
    static server_address parse(const std::string& text);
    // "a:1,b:2": for load spread over several servers.
    static std::vector<server_address> parse_list(const std::string& text);
    std::string to_string() const;
};

// One message as it came off the wire.
struct raw_message {
    wire_encoding encoding = wire_encoding::json;
    std::string text;                       // the JSON line, or the binary envelope
    std::vector<binary::section> sections;  // binary only
    lit_colors colors;                      // binary only: the sections, received
    std::size_t bytes = 0;                  // on the wire
};

// One thread may send while another receives (a pipelining test does), in plaintext and over TLS:
// the TLS record layer is one object for both directions, so its calls take a lock, held only
// while a call runs, never while waiting for the socket. Two threads sending at once, or two
// receiving, are not supported.
class connection {
  public:
    using clock = std::chrono::steady_clock;
    // Bytes done and the total (0 when unknown), for a progress bar.
    using progress = std::function<void(std::size_t, std::size_t)>;

    connection() = default;
    connection(connection&& other) noexcept;
    connection& operator=(connection&& other) noexcept;
    connection(const connection&) = delete;
    connection& operator=(const connection&) = delete;
    ~connection();

    // Throws std::runtime_error naming the address when it cannot connect in time (or the TLS
    // handshake fails). Over TLS with the default context (set_default_tls) when there is one.
    static connection open(const server_address& address, std::chrono::milliseconds timeout);
    // Over TLS with `tls` (nullptr: plaintext).
    static connection open(const server_address& address, std::chrono::milliseconds timeout,
                           const std::shared_ptr<const tls_client_context>& tls);

    void send(std::string_view bytes, std::chrono::milliseconds timeout, const progress& on_progress = {});
    void send(const binary_message& message, std::chrono::milliseconds timeout, const progress& on_progress = {});

    // Reads one message; throws std::runtime_error on timeout or a closed stream. The server's
    // draining notice is not a message: it is read past, and draining() says it came.
    raw_message receive_raw(std::chrono::milliseconds timeout, const progress& on_progress = {});
    // The same, decoded; an answer that is not fflight's throws std::runtime_error saying
    // "HOST:PORT does not speak fflight's protocol".
    response receive(std::chrono::milliseconds timeout, const progress& on_progress = {});

    // Whether the server closed the stream (a read returns end of file within `timeout`).
    bool closed_by_peer(std::chrono::milliseconds timeout);
    // Whether the server ends the stream within `timeout`: end of file, a reset, or (over TLS) an
    // alert or a truncated record, after which the connection is of no use; false when it is still
    // open at the timeout. What it sends before (decrypted over TLS) is appended to `seen`.
    bool wait_closed(std::chrono::milliseconds timeout, std::string* seen = nullptr);
    void close();
    int native_handle() const { return fd_; }
    bool tls() const { return ssl_ != nullptr; }
    // Whether the server said it is draining (docs/PROTOCOL.md, "Graceful shutdown"): it computes
    // nothing sent here since; what it had read is still answered.
    bool draining() const { return draining_; }
    // Whether `m` is that notice rather than an answer.
    static bool is_draining_notice(const raw_message& m);
    // The TLS cipher suite negotiated ("TLS_AES_128_GCM_SHA256"; empty without TLS).
    std::string tls_cipher() const;
    // How long the TLS handshake took (zero without TLS).
    std::chrono::nanoseconds handshake_time() const { return handshake_time_; }

  private:
    explicit connection(int fd) : fd_(fd) {}
    void handshake(const tls_client_context& tls, const std::string& host, clock::time_point deadline);
    // One send or receive on the socket or through TLS: the bytes moved, 0 at the end of the
    // stream (receive), or -1 with `wait` set to what to poll for before trying again.
    long send_some(const void* data, std::size_t size, short& wait);
    long receive_some(void* data, std::size_t size, short& wait);
    raw_message receive_message(clock::time_point deadline, const progress& on_progress);
    void send_all(const void* data, std::size_t size, clock::time_point deadline, const progress& on_progress = {},
                  std::size_t done = 0, std::size_t total = 0);
    // Waits for data; false at end of stream.
    bool fill(std::size_t bytes, clock::time_point deadline);
    void read_exact(std::byte* dst, std::size_t bytes, clock::time_point deadline, const progress& on_progress = {},
                    std::size_t done = 0, std::size_t total = 0);

    int fd_ = -1;
    void* ssl_ = nullptr;                   // SSL*, over TLS
    std::unique_ptr<std::mutex> ssl_lock_;  // over TLS: held for each SSL_read or SSL_write
    std::chrono::nanoseconds handshake_time_{0};
    std::string peer_;  // HOST:PORT, for messages
    std::vector<char> buffer_;
    std::size_t begin_ = 0, end_ = 0;
    bool draining_ = false;
};

// "HOST:PORT does not speak fflight's protocol (it answered "...")", the answer's start shown.
std::string not_fflight(const std::string& peer, std::string_view answer);

// An id for request k, as JSON text.
inline std::string request_id(std::uint64_t k) { return std::to_string(k); }

}  // namespace fflight::client
