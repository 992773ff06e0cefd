// One client connection: reads frames (JSON lines and binary frames, mixed
// freely), keeps up to max_in_flight requests in flight, writes responses
// as they complete (paired by id), and enforces the read, idle and write
// timeouts. Runs on its own strand; never computes on it.
#pragma once

#include <atomic>
#include <chrono>
#include <deque>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include <boost/asio/awaitable.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>

#include "server_context.hpp"

namespace fflight::server {

class session : public std::enable_shared_from_this<session> {
  public:
    using tcp = boost::asio::ip::tcp;

    session(tcp::socket socket, server_context& ctx);
    ~session();

    void start();
    // Thread-safe: closes the connection now.
    void close();
    // For the end of a drain: closes once every request the client had sent
    // by now (read already, or waiting in the socket) is answered and written
    // (those read from here on are answered `unavailable` by the handler), or
    // at `give_up`, whatever is left (a client flooding a draining server
    // never lets its reader catch up).
    void finish(std::chrono::steady_clock::time_point give_up);
    // Requests read but not yet answered.
    std::size_t in_flight() const { return in_flight_.load(); }

  private:
    // close()'s work, on the session's strand.
    void close_now();
    struct outgoing {
        std::string head;
        std::vector<std::span<const std::byte>> sections;
        std::shared_ptr<void> keep;           // owns what `sections` points into
        std::shared_ptr<budget_lease> lease;  // the request's share of the receive budget
        op_kind op = op_kind::light;
    };
    // over_budget: the buffer would have to grow past --max-receive-bytes.
    enum class read_status { ok, eof, failed, over_budget };

    boost::asio::awaitable<void> read_loop();
    boost::asio::awaitable<void> write_loop();

    boost::asio::awaitable<std::tuple<boost::system::error_code, std::size_t>> read_some(boost::asio::mutable_buffer b);
    // Closes the connection when a read or a write outlives its deadline.
    boost::asio::awaitable<void> watchdog();
    // After close(): drops what the client still sends, then closes the socket.
    boost::asio::awaitable<void> linger();

    // Reads until at least `bytes` are buffered.
    boost::asio::awaitable<read_status> fill(std::size_t bytes);
    // Reads into `dst` directly (after what the buffer holds).
    boost::asio::awaitable<read_status> read_exact(std::byte* dst, std::size_t bytes);
    boost::asio::awaitable<read_status> skip(std::uint64_t bytes);
    boost::asio::awaitable<read_status> read_json_line();
    // Drops the rest of a line (what is buffered and what follows, to its
    // '\n'); `dropped` counts its bytes.
    boost::asio::awaitable<read_status> drop_line(std::uint64_t& dropped);
    // Back to the initial buffer after a big message, when what is unread fits.
    void shrink_buffer();
    boost::asio::awaitable<read_status> read_binary_frame();
    boost::asio::awaitable<void> wait_for_slot();

    // The deadline for the next read: idle between messages, read_timeout
    // within one.
    std::chrono::steady_clock::time_point read_deadline() const;
    void message_started();

    // `lease`: the receive budget the request holds until its answer is written.
    request_handler::reply make_reply(wire_encoding encoding, std::shared_ptr<budget_lease> lease = nullptr);
    void answer_now(wire_encoding encoding, response&& r);
    void on_response(wire_encoding encoding, std::chrono::steady_clock::time_point received, response&& r,
                     std::shared_ptr<budget_lease> lease);
    void enqueue(outgoing&& m);
    void notify(boost::asio::steady_timer& t) { t.cancel(); }

    tcp::socket socket_;
    server_context& ctx_;
    boost::asio::steady_timer watchdog_timer_, writer_wakeup_, reader_wakeup_;
    std::string peer_;

    // The read buffer: [begin_, end_) holds unread bytes; json_padding
    // readable bytes always follow the capacity, so simdjson reads in place.
    // From the host_buffer pool: not zeroed, and recycled when a big line
    // leaves with its decoder.
    host_buffer buffer_;
    budget_lease buffer_lease_;  // what buffer_ holds beyond its initial size
    char* buf() { return buffer_.as<char>(); }
    std::size_t begin_ = 0, end_ = 0;
    std::chrono::steady_clock::time_point message_start_{};
    bool in_message_ = false;
    std::chrono::steady_clock::time_point last_activity_;
    bool reading_ = false;  // a read is pending: the watchdog may end it
    bool writing_ = false;  // a write is pending, since write_start_
    std::chrono::steady_clock::time_point write_start_{};
    bool timed_out_ = false;  // the watchdog closed the connection

    std::deque<outgoing> queue_;
    std::atomic<std::size_t> in_flight_{0};
    bool reading_done_ = false;
    bool finishing_ = false;       // finish(): close once what was sent before it is answered
    std::uint64_t received_ = 0;   // bytes read from the socket
    std::uint64_t finish_at_ = 0;  // received_ plus what waited in the socket at finish()
    std::chrono::steady_clock::time_point finish_deadline_{};  // finish()'s give_up
    bool finished() const;
    bool peer_done_ = false;  // the peer ended its side of the stream
    bool closed_ = false;
};

}  // namespace fflight::server
