// One client connection: reads frames (JSON lines and binary frames, mixed
// freely), keeps up to max_in_flight requests in flight, writes responses
// as they complete (paired by id), and enforces the read, idle and write
// timeouts. Runs on its own strand; never computes on it. Its pieces: the
// frame reader (framing), read_buffer (buffer growth and the receive
// budget), watchdog (the deadlines), response_writer (encoding, the queue,
// the writes) and session_drain (finish and the lingering close).
#pragma once

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <tuple>

#include <boost/asio/awaitable.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>

#include "connection_stream.hpp"
#include "fflight/frame_reader.hpp"
#include "read_buffer.hpp"
#include "response_writer.hpp"
#include "server_context.hpp"
#include "session_drain.hpp"
#include "watchdog.hpp"

namespace fflight::server {

// How a connection's messages are framed and limited (--max-message-bytes,
// the decoder's limits, how much of a refused frame is read for its id):
// for the TCP sessions and --stdio alike.
frame_limits message_limits(const config& cfg, const request_handler& handler);

// One answered request in the metrics, `seconds` after it was read: for the
// TCP sessions and --stdio alike.
void record_response(metrics& m, const response& r, double seconds);

class session : public std::enable_shared_from_this<session> {
  public:
    using tcp = boost::asio::ip::tcp;

    // `stream`: TCP, or TLS with its handshake done.
    session(connection_stream stream, server_context& ctx);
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
    // For the start of a drain: tells the client, in a line of its own after the answers
    // already due, that no new job will be computed on this connection (docs/PROTOCOL.md,
    // "Graceful shutdown"): a client that knows the notice sends no more here, and sends the
    // jobs left unanswered, or answered unavailable, elsewhere. Once per connection.
    void notice_draining();
    // Requests read but not yet answered.
    std::size_t in_flight() const { return in_flight_.load(); }

  private:
    // close()'s work, on the session's strand.
    void close_now();
    // over_budget: the buffer would have to grow past --max-receive-bytes.
    enum class read_status { ok, eof, failed, over_budget };

    boost::asio::awaitable<void> read_loop();
    boost::asio::awaitable<void> write_loop();

    boost::asio::awaitable<std::tuple<boost::system::error_code, std::size_t>> read_some(boost::asio::mutable_buffer b);

    // Reads until at least `bytes` are buffered.
    boost::asio::awaitable<read_status> fill(std::size_t bytes);
    // Reads into `dst` directly (after what the buffer holds).
    boost::asio::awaitable<read_status> read_exact(std::span<std::byte> dst);
    boost::asio::awaitable<read_status> skip(std::uint64_t bytes);
    boost::asio::awaitable<void> wait_for_slot();
    std::string_view unread() const { return buffer_.unread(); }

    // What the frame reader said: done here (buffering, the receive budget,
    // reading a frame's sections) or handed to the request handler.
    boost::asio::awaitable<read_status> take(frame_reader::step s);
    void note(const frame_reader::step& s);
    void take_line(std::string_view line);
    delivery handed_over(delivery::text holding) const;
    delivery read_now(delivery::text holding) const;
    boost::asio::awaitable<read_status> take_frame(binary_request_frame f);
    boost::asio::awaitable<read_status> refuse(frame_reader::step s);
    void message_done();

    // The deadline for the pending read (the watchdog asks): idle between
    // messages, read_timeout within one.
    watchdog::deadline read_deadline() const;
    // The watchdog's verdict: `what` outlived its deadline.
    void timed_out(const char* what);

    // `lease`: the receive budget the request holds until its answer is written.
    request_handler::reply make_reply(wire_encoding encoding, std::shared_ptr<budget_lease> lease = nullptr);
    void answer_now(wire_encoding encoding, response&& r);
    void on_response(wire_encoding encoding, std::chrono::steady_clock::time_point received, response&& r,
                     std::shared_ptr<budget_lease> lease);
    void enqueue(response_writer::outgoing&& m);
    void notify(boost::asio::steady_timer& t) { t.cancel(); }
    // A TLS ClientHello on a plaintext port: refused (logged, counted).
    bool tls_on_plain_port();

    connection_stream stream_;
    server_context& ctx_;
    std::string peer_;
    watchdog watchdog_;
    boost::asio::steady_timer reader_wakeup_;
    response_writer writer_;

    read_buffer buffer_;
    frame_reader reader_;
    // between: no message begun; reading: one is begun; owed: its answer is
    // owed (counted in in_flight_).
    enum class message_state { between, reading, owed };
    message_state message_ = message_state::between;
    std::chrono::steady_clock::time_point message_start_{};
    std::shared_ptr<budget_lease> frame_lease_;  // a frame's sections, from its reserve step to its answer
    std::chrono::steady_clock::time_point last_activity_;
    std::uint64_t reads_ = 0;        // read calls on the connection (--verbose logs a frame's)
    bool first_bytes_seen_ = false;  // the connection's first bytes were looked at (tls_on_plain_port)

    std::atomic<std::size_t> in_flight_{0};
    // reading: the client may send more; peer_ended: its side of the stream
    // is closed (what is buffered is still read); done: the read loop is over.
    enum class input_state { reading, peer_ended, done };
    input_state input_ = input_state::reading;
    session_drain drain_;
    bool noticed_ = false;    // the draining notice is written (on the strand)
    const std::uint64_t id_;  // the owner of its jobs in the dispatcher (cancel on close)
    // Finishing is done (see session_drain::finished).
    bool finished() const;
    bool closed() const { return drain_.closed(); }
    bool finishing() const { return drain_.finishing(); }
};

}  // namespace fflight::server
