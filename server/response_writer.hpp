// A connection's write path: each answer encoded in its request's encoding
// (a big JSON answer on the codec pool, off the I/O thread), queued in the
// order the answers complete, and written one at a time under the
// watchdog's write deadline, its bytes counted in the metrics. The session's
// write loop decides when to write, wait or stop (the connection's end is
// its business); this is what it writes with.
#pragma once

#include <chrono>
#include <cstddef>
#include <deque>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <boost/asio/awaitable.hpp>
#include <boost/asio/buffer.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>

#include "connection_stream.hpp"
#include "fflight/request_handler.hpp"
#include "server_context.hpp"
#include "watchdog.hpp"

namespace fflight::server {

class response_writer {
  public:
    using tcp = boost::asio::ip::tcp;
    struct outgoing {
        std::string head;
        std::vector<std::span<const std::byte>> sections;
        std::shared_ptr<void> keep;           // owns what `sections` points into
        std::shared_ptr<budget_lease> lease;  // the request's share of the receive budget
        op_kind op = op_kind::light;
    };

    response_writer(connection_stream& stream, server_context& ctx, watchdog& dog, const std::string& peer);

    // The answer's bytes, in its request's encoding.
    static outgoing encode(wire_encoding encoding, std::shared_ptr<response> r, std::shared_ptr<budget_lease> lease,
                           std::size_t offload_vertices);
    // Encodes the answer and gives it to `queue` on the session's strand: at
    // once, or once the codec pool has encoded a big JSON answer (`queue`
    // holds the session while it waits).
    template <class Queue>
    void encode(wire_encoding encoding, std::shared_ptr<response> r, std::shared_ptr<budget_lease> lease, Queue queue);

    void push(outgoing&& m) {
        queue_.push_back(std::move(m));
        wake();
    }
    bool empty() const { return queue_.empty(); }
    outgoing pop();
    // Writes `m`; false when the connection is done with (the watchdog's
    // write timeout, or a failed write).
    boost::asio::awaitable<bool> write(const outgoing& m);

    // Waits for an answer, a wake(), or `until`.
    boost::asio::awaitable<void> wait(std::chrono::steady_clock::time_point until);
    void wake() { wakeup_.cancel(); }

  private:
    // Tens of megabytes of JSON text: encoded on the codec pool, into pooled memory.
    static bool big_json(wire_encoding encoding, const response& r, std::size_t offload_vertices);

    connection_stream& stream_;
    server_context& ctx_;
    watchdog& watchdog_;
    const std::string& peer_;
    boost::asio::steady_timer wakeup_;
    std::deque<outgoing> queue_;
    std::vector<boost::asio::const_buffer> buffers_;
};

template <class Queue>
void response_writer::encode(wire_encoding encoding, std::shared_ptr<response> r, std::shared_ptr<budget_lease> lease,
                             Queue queue) {
    if (!big_json(encoding, *r, ctx_.cfg.offload_vertices)) {
        queue(encode(encoding, std::move(r), std::move(lease), ctx_.cfg.offload_vertices));
        return;
    }
    boost::asio::post(ctx_.codec_pool,
                      [strand = stream_.socket().get_executor(), offload = ctx_.cfg.offload_vertices, encoding,
                       r = std::move(r), lease = std::move(lease), queue = std::move(queue)] {
                          outgoing m = encode(encoding, r, lease, offload);
                          boost::asio::post(strand, [queue, m = std::move(m)]() mutable { queue(std::move(m)); });
                      });
}

}  // namespace fflight::server
