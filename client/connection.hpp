// A blocking connection to fflightd, for the client's one-shot commands and
// the tests: send a request in either encoding, read one response (JSON line
// or binary frame) with a deadline. The load generator has its own
// asynchronous loop (load_generator).
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "fflight/job_codec.hpp"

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

    // Throws std::runtime_error naming the address when it cannot connect in time.
    static connection open(const server_address& address, std::chrono::milliseconds timeout);

    void send(std::string_view bytes, std::chrono::milliseconds timeout, const progress& on_progress = {});
    void send(const binary_message& message, std::chrono::milliseconds timeout, const progress& on_progress = {});

    // Reads one message; throws std::runtime_error on timeout or a closed stream.
    raw_message receive_raw(std::chrono::milliseconds timeout, const progress& on_progress = {});
    // The same, decoded; an answer that is not fflight's throws std::runtime_error saying
    // "HOST:PORT does not speak fflight's protocol".
    response receive(std::chrono::milliseconds timeout, const progress& on_progress = {});

    // Whether the server closed the stream (a read returns end of file within `timeout`).
    bool closed_by_peer(std::chrono::milliseconds timeout);
    void close();
    int native_handle() const { return fd_; }

  private:
    explicit connection(int fd) : fd_(fd) {}
    void send_all(const void* data, std::size_t size, clock::time_point deadline, const progress& on_progress = {},
                  std::size_t done = 0, std::size_t total = 0);
    // Waits for data; false at end of stream.
    bool fill(std::size_t bytes, clock::time_point deadline);
    void read_exact(std::byte* dst, std::size_t bytes, clock::time_point deadline, const progress& on_progress = {},
                    std::size_t done = 0, std::size_t total = 0);

    int fd_ = -1;
    std::string peer_;  // HOST:PORT, for messages
    std::vector<char> buffer_;
    std::size_t begin_ = 0, end_ = 0;
};

// "HOST:PORT does not speak fflight's protocol (it answered "...")", the answer's start shown.
std::string not_fflight(const std::string& peer, std::string_view answer);

// An id for request k, as JSON text.
inline std::string request_id(std::uint64_t k) { return std::to_string(k); }

}  // namespace fflight::client
