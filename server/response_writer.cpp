// response_writer: encoding an answer, the queue, and one write.
#include "response_writer.hpp"

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>

#include "fflight/binary_frame.hpp"
#include "fflight/job_codec.hpp"
#include "log.hpp"

namespace fflight::server {

namespace asio = boost::asio;

response_writer::response_writer(connection_stream& stream, server_context& ctx, watchdog& dog, const std::string& peer)
    : stream_(stream), ctx_(ctx), watchdog_(dog), peer_(peer), wakeup_(stream.socket().get_executor()) {}

bool response_writer::big_json(wire_encoding encoding, const response& r, std::size_t offload_vertices) {
    return encoding == wire_encoding::json && r.vertices >= offload_vertices;
}

response_writer::outgoing response_writer::encode(wire_encoding encoding, std::shared_ptr<response> r,
                                                  std::shared_ptr<budget_lease> lease, std::size_t offload_vertices) {
    outgoing m;
    m.op = r->op;
    m.lease = std::move(lease);
    if (big_json(encoding, *r, offload_vertices)) {
        // Pooled memory, no zero-fill.
        auto text = std::make_shared<json_text>(encode_json_response_pooled(*r));
        m.sections = {text->bytes()};
        m.keep = std::move(text);
    } else if (encoding == wire_encoding::json) {
        m.head = encode_json_response(*r);
    } else {
        binary_message b = encode_binary_response(*r);
        m.head = std::move(b.head);
        m.sections = std::move(b.sections);
        m.keep = std::move(r);
    }
    return m;
}

response_writer::outgoing response_writer::pop() {
    outgoing m = std::move(queue_.front());
    queue_.pop_front();
    return m;
}

asio::awaitable<bool> response_writer::write(const outgoing& m) {
    buffers_.clear();
    buffers_.push_back(asio::buffer(m.head));
    for (const auto& s : m.sections) buffers_.push_back(asio::buffer(s.data(), s.size()));
    watchdog_.write_started();
    const auto [ec, written] = co_await stream_.write(buffers_);
    watchdog_.write_ended();
    if (watchdog_.timed_out()) co_return false;  // the watchdog closed the connection: a write timeout
    if (ec) {
        log_debug("closing " + peer_ + ": write failed: " + ec.message());
        co_return false;
    }
    ctx_.metrics.add_bytes_out(written);
    co_return true;
}

asio::awaitable<void> response_writer::wait(std::chrono::steady_clock::time_point until) {
    wakeup_.expires_at(until);
    co_await wakeup_.async_wait(asio::as_tuple(asio::use_awaitable));
}

}  // namespace fflight::server
