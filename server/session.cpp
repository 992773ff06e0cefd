// The connection's coroutines joined: the reader does what the frame reader
// says (buffering in the read buffer, within the receive budget; reading a
// frame's sections; skipping what is refused) and hands requests to the
// handler; the writer loop writes the answers through the response writer
// as they complete; the watchdog and the drain say when the connection ends.
#include "session.hpp"

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/use_awaitable.hpp>

#include "fflight/binary_frame.hpp"
#include "fflight/job_codec.hpp"
#include "log.hpp"
#include "retry_hint.hpp"

namespace fflight::server {

namespace asio = boost::asio;
using clock_type = std::chrono::steady_clock;
constexpr auto use_tuple = asio::as_tuple(asio::use_awaitable);

namespace {

error receive_budget_error(const receive_budget& b) {
    return error(error_code::busy, "",
                 "the server is receiving " + std::to_string(b.used()) +
                     " bytes of other requests (--max-receive-bytes " + std::to_string(b.limit()) + "): retry later");
}

}  // namespace

frame_limits message_limits(const config& cfg, const request_handler& handler) {
    return frame_limits{cfg.max_message_bytes, cfg.max_id_envelope_bytes, handler.limits()};
}

void record_response(metrics& m, const response& r, double seconds) {
    m.record(r.op, r.ok, r.code, seconds);
    if (r.ok && r.op == op_kind::light) m.record_job(r.vertices, r.stats);
}

namespace {
std::atomic<std::uint64_t> next_session_id{0};  // a session's id: its jobs' owner in the dispatcher
}  // namespace

session::session(connection_stream stream, server_context& ctx)
    : stream_(std::move(stream)),
      ctx_(ctx),
      watchdog_(stream_.socket().get_executor(), ctx.cfg),
      reader_wakeup_(stream_.socket().get_executor()),
      writer_(stream_, ctx, watchdog_, peer_),
      buffer_(ctx.cfg.receive_buffer_bytes, ctx.receiving),
      reader_(message_limits(ctx.cfg, ctx.handler)),
      last_activity_(clock_type::now()),
      id_(next_session_id.fetch_add(1) + 1) {
    boost::system::error_code ec;
    const auto remote = stream_.socket().remote_endpoint(ec);
    peer_ = ec ? "?" : remote.address().to_string() + ":" + std::to_string(remote.port());
    ctx_.metrics.connection_opened();
}

session::~session() { ctx_.metrics.connection_closed(); }

void session::start() {
    auto self = shared_from_this();
    log_debug("connection from " + peer_);
    asio::co_spawn(
        stream_.socket().get_executor(), [self]() -> asio::awaitable<void> { co_await self->read_loop(); },
        asio::detached);
    asio::co_spawn(
        stream_.socket().get_executor(), [self]() -> asio::awaitable<void> { co_await self->write_loop(); },
        asio::detached);
    // A connection whose TLS handshake ended after the drain began.
    if (ctx_.handler.state() == service_state::draining) notice_draining();
    asio::co_spawn(
        stream_.socket().get_executor(),
        [self]() -> asio::awaitable<void> {
            co_await self->watchdog_.run([s = self.get()] { return s->read_deadline(); },
                                         [s = self.get()](const char* what) { s->timed_out(what); });
        },
        asio::detached);
}

void session::timed_out(const char* what) {
    log_debug("closing " + peer_ + ": " + what);
    close();
}

void session::close() {
    asio::post(stream_.socket().get_executor(), [self = shared_from_this()] { self->close_now(); });
}

void session::close_now() {
    if (!drain_.close()) return;
    // Nobody will read the answers: the queued jobs go, a running large job
    // stops at its next slice.
    if (const std::size_t n = ctx_.handler.jobs().cancel(id_); n != 0) {
        log_debug("closing " + peer_ + ": " + std::to_string(n) + " job(s) cancelled");
    }
    watchdog_.stop();
    writer_.wake();
    reader_wakeup_.cancel();
    // A lingering close: the FIN goes out after the answers already
    // written, and what the client still sends is read and dropped.
    session_drain::linger_close(stream_.socket(), ctx_.cfg.linger_timeout, shared_from_this());
}

void session::finish(clock_type::time_point give_up) {
    asio::post(stream_.socket().get_executor(), [self = shared_from_this(), give_up] {
        // What the client had sent by now is read (and answered) before the
        // connection closes: the bytes waiting in the socket count too.
        boost::system::error_code ec;
        const std::size_t waiting = self->stream_.socket().available(ec);
        self->drain_.finish(ec ? 0 : waiting, give_up);
        self->writer_.wake();
    });
}

void session::notice_draining() {
    asio::post(stream_.socket().get_executor(), [self = shared_from_this()] {
        if (self->noticed_ || self->closed()) return;
        self->noticed_ = true;
        response r = response::failure(
            "null", op_kind::light,
            error(error_code::unavailable, "",
                  "the server is draining: it computes no new job on this connection; every job it had "
                  "read is answered, the others get unavailable or no answer and were not computed"));
        r.notice = "draining";
        // Written like an answer (the writer counts it out), but no request's: not in the metrics.
        ++self->in_flight_;
        self->writer_.encode(wire_encoding::json, std::make_shared<response>(std::move(r)), nullptr,
                             [self](response_writer::outgoing&& m) { self->enqueue(std::move(m)); });
    });
}

bool session::finished() const { return drain_.finished(watchdog_.reading(), in_flight_.load()); }

watchdog::deadline session::read_deadline() const {
    if (message_ != message_state::between) return {message_start_ + ctx_.cfg.read_timeout, "read timeout"};
    if (in_flight_.load() > 0) return {};  // waiting on our answers is not idling
    return {last_activity_ + ctx_.cfg.idle_timeout, "idle timeout"};
}

// ---- reading ----------------------------------------------------------------

// A plain read; the watchdog ends it when it outlives its deadline. (Racing
// the read against a timer with || would drop bytes a read had already taken
// in when the timer wins the race.)
asio::awaitable<std::tuple<boost::system::error_code, std::size_t>> session::read_some(asio::mutable_buffer b) {
    watchdog_.read_started();
    if (finishing()) writer_.wake();  // it may be done now
    auto result = co_await stream_.read_some(b);
    ++reads_;
    watchdog_.read_ended();
    drain_.count_received(std::get<1>(result));
    if (watchdog_.timed_out()) std::get<0>(result) = asio::error::timed_out;
    // Bytes a read took in as the connection closed are not a request: one
    // read now could no longer be answered.
    if (closed() && !std::get<0>(result)) std::get<0>(result) = asio::error::operation_aborted;
    co_return result;
}

asio::awaitable<session::read_status> session::fill(std::size_t bytes) {
    while (buffer_.size() < bytes) {
        if (closed()) co_return read_status::failed;
        if (!buffer_.make_room(bytes, ctx_.cfg.max_message_bytes)) co_return read_status::over_budget;
        const std::span<char> space = buffer_.space();
        auto [ec, n] = co_await read_some(asio::buffer(space.data(), space.size()));
        if (ec) {
            if (ec != asio::error::eof) log_debug("closing " + peer_ + ": read failed: " + ec.message());
            co_return ec == asio::error::eof ? read_status::eof : read_status::failed;
        }
        buffer_.commit(n);
        ctx_.metrics.add_bytes_in(n);
        if (!first_bytes_seen_ && tls_on_plain_port()) co_return read_status::failed;
        // Not last_activity_: whitespace between messages is not activity,
        // or a byte a minute would hold a connection forever.
    }
    co_return read_status::ok;
}

bool session::tls_on_plain_port() {
    if (stream_.tls() || buffer_.size() < 2) {
        first_bytes_seen_ = stream_.tls();
        return false;
    }
    first_bytes_seen_ = true;
    // A TLS record of type handshake (22), version 3.x: a ClientHello. An
    // fflight message never starts so (a JSON line, or a binary frame's magic).
    const std::string_view head = unread().substr(0, 2);
    if (head[0] != '\x16' || head[1] != '\x03') return false;
    ctx_.tls->tls_on_plain.fetch_add(1, std::memory_order_relaxed);
    log_warn("refusing " + peer_ + ": a TLS handshake on a plaintext port (fflightd runs without --tls-cert)");
    return true;
}

asio::awaitable<session::read_status> session::read_exact(std::span<std::byte> dst) {
    std::size_t got = buffer_.take(dst);
    // A small section (a scene's objects) is read into the buffer with whatever follows it, so the
    // next sections are taken from there: no read a section. A large one goes straight into its
    // target, without the copy.
    while (got < dst.size() && dst.size() - got <= buffer_.capacity() / 4) {
        if (co_await fill(dst.size() - got) != read_status::ok) {
            log_debug("closing " + peer_ + ": read failed in a binary section");
            co_return read_status::failed;
        }
        got += buffer_.take(dst.subspan(got));
        last_activity_ = clock_type::now();
    }
    while (got < dst.size()) {
        if (closed()) co_return read_status::failed;
        auto [ec, n] = co_await read_some(asio::buffer(dst.data() + got, dst.size() - got));
        if (ec) {
            log_debug("closing " + peer_ + ": read failed in a binary section: " + ec.message());
            co_return read_status::failed;
        }
        got += n;
        ctx_.metrics.add_bytes_in(n);
        last_activity_ = clock_type::now();
    }
    co_return read_status::ok;
}

asio::awaitable<session::read_status> session::skip(std::uint64_t bytes) {
    for (;;) {
        bytes -= buffer_.drop(bytes);
        if (bytes == 0) break;
        const auto want = static_cast<std::size_t>(std::min<std::uint64_t>(bytes, buffer_.capacity()));
        if (co_await fill(want) != read_status::ok) co_return read_status::failed;
    }
    co_return read_status::ok;
}

asio::awaitable<void> session::wait_for_slot() {
    while (!closed() && in_flight_.load() >= ctx_.cfg.max_in_flight) {
        reader_wakeup_.expires_at(clock_type::time_point::max());
        co_await reader_wakeup_.async_wait(use_tuple);
    }
}

asio::awaitable<void> session::read_loop() {
    read_status status = read_status::ok;
    while (status == read_status::ok && !closed()) {
        if (message_ == message_state::between) co_await wait_for_slot();
        status = co_await take(reader_.next(unread(), input_ != input_state::reading));
    }
    input_ = input_state::done;
    if (status == read_status::failed || status == read_status::over_budget) {
        close();
    } else {
        writer_.wake();  // the writer closes once every answer is out
    }
}

void session::note(const frame_reader::step& s) {
    using action = frame_reader::action;
    const bool message = s.what == action::line || s.what == action::frame || s.what == action::refuse;
    if (message_ == message_state::between && (reader_.in_message() || message)) {
        message_ = message_state::reading;
        message_start_ = clock_type::now();
    }
    // A frame's answer is owed from its header on (a finishing writer waits
    // for it), a line's once the line is whole.
    if (message_ == message_state::reading && (reader_.in_frame() || message)) {
        message_ = message_state::owed;
        ++in_flight_;
    }
}

void session::message_done() {
    message_ = message_state::between;
    buffer_.shrink();
    last_activity_ = clock_type::now();
}

asio::awaitable<session::read_status> session::take(frame_reader::step s) {
    buffer_.consume(s.consumed);
    note(s);
    switch (s.what) {
        case frame_reader::action::need: {
            const read_status st = co_await fill(s.need);
            if (st == read_status::over_budget) {
                co_return co_await take(reader_.cannot_buffer(unread(), receive_budget_error(ctx_.receiving)));
            }
            if (st != read_status::eof) co_return st;
            // What is buffered is read to its end: a last line without '\n' is answered.
            input_ = input_state::peer_ended;
            co_return read_status::ok;
        }
        case frame_reader::action::line:
            take_line(s.line);
            message_done();
            co_return read_status::ok;
        case frame_reader::action::reserve:
            frame_lease_ = std::make_shared<budget_lease>();
            if (!frame_lease_->grow_to(ctx_.receiving, static_cast<std::size_t>(s.reserve))) {
                frame_lease_.reset();
                co_return co_await take(reader_.cannot_buffer(unread(), receive_budget_error(ctx_.receiving)));
            }
            co_return read_status::ok;
        case frame_reader::action::frame:
            co_return co_await take_frame(std::move(*s.frame));
        case frame_reader::action::refuse:
            co_return co_await refuse(std::move(s));
        case frame_reader::action::end:
            co_return read_status::eof;
        case frame_reader::action::fail:
            break;
    }
    co_return read_status::failed;
}

// A request decoded later, on the codec pool: read whole now, so a drain
// begun before it is decoded does not refuse it.
delivery session::handed_over(delivery::text holding) const {
    delivery d = read_now(holding);
    d.received = ctx_.handler.state() == service_state::ready ? delivery::arrival::while_ready : delivery::arrival::now;
    return d;
}

// A request read whole now, from this connection (its deadline runs from
// now; its job is cancelled when the connection closes).
delivery session::read_now(delivery::text holding) const {
    delivery d;
    d.holding = holding;
    d.read_at = clock_type::now();
    d.owner = id_;
    return d;
}

void session::take_line(std::string_view line) {
    if (line.size() >= ctx_.cfg.offload_bytes) {
        // Decode off the I/O thread; the old buffer and its share of
        // the receive budget go with the task.
        auto [owned, lease] = buffer_.hand_off();
        asio::post(ctx_.codec_pool,
                   [owned, line, reply = make_reply(wire_encoding::json, lease),
                    how = handed_over(delivery::text::padded), this] { ctx_.handler.handle_json(line, how, reply); });
    } else {
        ctx_.handler.handle_json(line, read_now(delivery::text::padded), make_reply(wire_encoding::json));
    }
}

asio::awaitable<session::read_status> session::refuse(frame_reader::step s) {
    response answer = request_handler::failure(s.id, *s.refusal);
    // The frame reader's only busy refusal is the receive budget's (--max-receive-bytes).
    if (answer.code == error_code::busy)
        answer.retry_after_ms = retry_after_ms(ctx_.handler.jobs().queue_seconds(), receive_retry_floor_ms);
    answer_now(s.encoding, std::move(answer));
    if (s.last) {
        log_debug(std::string("closing ") + peer_ + " after its answer: " + s.refusal->what());
        co_return read_status::eof;
    }
    // Answered first: a client that reads the answer can stop sending.
    const read_status st = co_await skip(s.skip);
    frame_lease_.reset();
    if (st != read_status::ok) co_return read_status::failed;
    message_done();
    co_return read_status::ok;
}

asio::awaitable<session::read_status> session::take_frame(binary_request_frame f) {
    // The arrays go straight into the buffers the kernel reads.
    const std::uint64_t reads_before = reads_;
    std::size_t sections = 0, bytes = 0;
    for (const std::span<std::byte> target : f.targets()) {
        if (co_await read_exact(target) != read_status::ok) co_return read_status::failed;
        ++sections;
        bytes += target.size();
    }
    if (log_enabled(log_level::debug))
        log_debug("binary frame from " + peer_ + ": " + std::to_string(sections) + " sections, " +
                  std::to_string(bytes) + " bytes, read in " + std::to_string(reads_ - reads_before) + " reads");
    auto lease = std::move(frame_lease_);
    if (f.mesh.vertex_count >= ctx_.cfg.offload_vertices) {
        auto owned = std::make_shared<binary_request_frame>(std::move(f));
        asio::post(ctx_.codec_pool,
                   [owned, reply = make_reply(wire_encoding::binary, lease), how = handed_over(delivery::text::plain),
                    this] { ctx_.handler.handle_binary(owned->envelope, std::move(owned->mesh), reply, how); });
    } else {
        ctx_.handler.handle_binary(f.envelope, std::move(f.mesh), make_reply(wire_encoding::binary, lease),
                                   read_now(delivery::text::plain));
    }
    message_done();
    co_return read_status::ok;
}

// ---- answering ----------------------------------------------------------------

request_handler::reply session::make_reply(wire_encoding encoding, std::shared_ptr<budget_lease> lease) {
    auto self = shared_from_this();
    const auto received = clock_type::now();
    auto gate = ctx_.gate;
    // The lease goes with the answer, and is given back once it is written.
    return [self, encoding, received, gate, lease = std::move(lease)](response&& r) {
        gate->run([&] {
            asio::post(self->stream_.socket().get_executor(),
                       [self, encoding, received, lease, r = std::move(r)]() mutable {
                           self->on_response(encoding, received, std::move(r), std::move(lease));
                       });
        });
    };
}

void session::answer_now(wire_encoding encoding, response&& r) { make_reply(encoding)(std::move(r)); }

namespace {
// One line per answer (--log-requests).
void log_request(const std::string& peer, wire_encoding encoding, const response& r, double seconds) {
    log_info("request peer=" + peer + " id=" + r.id + " op=" + std::string(to_string(r.op)) +
             " encoding=" + (encoding == wire_encoding::json ? "json" : "binary") +
             " outcome=" + (r.ok ? std::string("ok") : std::string(to_string(r.code))) +
             " vertices=" + std::to_string(r.vertices) + " batch=" + std::to_string(r.stats.batch_size) +
             " queue_us=" + std::to_string(r.stats.queue_us) + " compute_us=" + std::to_string(r.stats.compute_us) +
             " total_us=" + std::to_string(static_cast<long long>(seconds * 1e6)) +
             (r.ok ? "" : " message=\"" + escape_control(r.message) + "\""));
}
}  // namespace

void session::on_response(wire_encoding encoding, clock_type::time_point received, response&& r,
                          std::shared_ptr<budget_lease> lease) {
    const double seconds = std::chrono::duration<double>(clock_type::now() - received).count();
    record_response(ctx_.metrics, r, seconds);
    if (ctx_.cfg.log_requests) log_request(peer_, encoding, r, seconds);
    if (closed()) {
        --in_flight_;
        return;
    }
    writer_.encode(encoding, std::make_shared<response>(std::move(r)), std::move(lease),
                   [self = shared_from_this()](response_writer::outgoing&& m) { self->enqueue(std::move(m)); });
}

void session::enqueue(response_writer::outgoing&& m) {
    if (closed()) {
        --in_flight_;
        return;
    }
    writer_.push(std::move(m));
}

asio::awaitable<void> session::write_loop() {
    while (!closed()) {
        if (drain_.gave_up()) break;  // finish() gives up (a flood)
        if (writer_.empty()) {
            if (input_ == input_state::done && in_flight_.load() == 0) break;  // every request answered
            if (finished()) break;
            co_await writer_.wait(drain_.writer_wait());
            continue;
        }
        const response_writer::outgoing m = writer_.pop();
        if (!co_await writer_.write(m)) break;
        last_activity_ = clock_type::now();
        --in_flight_;  // at 0, the idle clock starts from last_activity_
        notify(reader_wakeup_);
    }
    close_now();  // on the strand: no request can be read between the check above and the close
}

}  // namespace fflight::server
