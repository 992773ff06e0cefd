// The connection's two coroutines (reader and writer) and the frame reading.
#include "session.hpp"

#include <cstring>

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/experimental/awaitable_operators.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>

#include "fflight/binary_frame.hpp"
#include "fflight/job_codec.hpp"
#include "log.hpp"

namespace fflight::server {

namespace asio = boost::asio;
using namespace asio::experimental::awaitable_operators;
using clock_type = std::chrono::steady_clock;
constexpr auto use_tuple = asio::as_tuple(asio::use_awaitable);

namespace {
constexpr std::size_t initial_buffer = 64 * 1024;
constexpr std::size_t max_id_envelope = 1 << 20;          // read an oversized frame's envelope for its id up to this
constexpr auto linger_timeout = std::chrono::seconds(2);  // reading what a closed connection's client still sends

// The id of a request whose text starts `{"id":…` (what fflight and most
// clients write), from a prefix too long or too partial to parse whole;
// "null" otherwise. So a refused line's answer still names its request.
std::string leading_id(std::string_view text) {
    std::size_t i = 0;
    auto ws = [&] {
        while (i < text.size() && (text[i] == ' ' || text[i] == '\t' || text[i] == '\r')) ++i;
    };
    auto expect = [&](std::string_view s) {
        ws();
        if (text.substr(i, s.size()) != s) return false;
        i += s.size();
        return true;
    };
    if (!expect("{") || !expect("\"id\"") || !expect(":")) return "null";
    ws();
    const std::size_t from = i;
    if (i < text.size() && text[i] == '"') {
        for (++i; i < text.size() && text[i] != '"'; ++i) {
            if (text[i] == '\\') ++i;
        }
        if (i >= text.size() || i - from > 1024) return "null";
        ++i;
    } else {
        while (i < text.size() && i - from <= 64 && std::strchr("+-.0123456789eE", text[i]) != nullptr) ++i;
    }
    if (i == from || i >= text.size()) return "null";
    return peek_id("{\"id\":" + std::string(text.substr(from, i - from)) + "}");
}

error receive_budget_error(const receive_budget& b) {
    return error(error_code::busy, "",
                 "the server is receiving " + std::to_string(b.used()) +
                     " bytes of other requests (--max-receive-bytes " + std::to_string(b.limit()) + "): retry later");
}

bool is_space(char c) { return c == ' ' || c == '\n' || c == '\r' || c == '\t'; }

std::uint64_t saturating_add(std::uint64_t a, std::uint64_t b) { return a + b < a ? UINT64_MAX : a + b; }
}  // namespace

session::session(tcp::socket socket, server_context& ctx)
    : socket_(std::move(socket)),
      ctx_(ctx),
      watchdog_timer_(socket_.get_executor()),
      writer_wakeup_(socket_.get_executor()),
      reader_wakeup_(socket_.get_executor()),
      buffer_(initial_buffer + json_padding),
      last_activity_(clock_type::now()) {
    boost::system::error_code ec;
    const auto remote = socket_.remote_endpoint(ec);
    peer_ = ec ? "?" : remote.address().to_string() + ":" + std::to_string(remote.port());
    ctx_.metrics.connection_opened();
}

session::~session() { ctx_.metrics.connection_closed(); }

void session::start() {
    auto self = shared_from_this();
    log_debug("connection from " + peer_);
    asio::co_spawn(
        socket_.get_executor(), [self]() -> asio::awaitable<void> { co_await self->read_loop(); }, asio::detached);
    asio::co_spawn(
        socket_.get_executor(), [self]() -> asio::awaitable<void> { co_await self->write_loop(); }, asio::detached);
    asio::co_spawn(
        socket_.get_executor(), [self]() -> asio::awaitable<void> { co_await self->watchdog(); }, asio::detached);
}

void session::close() {
    asio::post(socket_.get_executor(), [self = shared_from_this()] { self->close_now(); });
}

void session::close_now() {
    if (closed_) return;
    closed_ = true;
    watchdog_timer_.cancel();
    writer_wakeup_.cancel();
    reader_wakeup_.cancel();
    // A lingering close: the FIN goes out after the answers already
    // written, and what the client still sends is read and dropped.
    // Closing over unread bytes would make the kernel reset the
    // connection and discard answers it has not delivered yet (a drain
    // under load would lose answered jobs).
    boost::system::error_code ec;
    socket_.shutdown(tcp::socket::shutdown_send, ec);
    socket_.cancel(ec);  // the reader's pending read
    asio::co_spawn(socket_.get_executor(), linger(), asio::detached);
}

void session::finish(clock_type::time_point give_up) {
    asio::post(socket_.get_executor(), [self = shared_from_this(), give_up] {
        self->finishing_ = true;
        // What the client had sent by now is read (and answered) before the
        // connection closes: the bytes waiting in the socket count too.
        boost::system::error_code ec;
        const std::size_t waiting = self->socket_.available(ec);
        self->finish_at_ = self->received_ + (ec ? 0 : waiting);
        self->finish_deadline_ = give_up;
        self->notify(self->writer_wakeup_);
    });
}

bool session::finished() const {
    // The reader waits on the socket (so what it has buffered is handled),
    // it has read everything sent before finish(), and every answer is out.
    return finishing_ && reading_ && received_ >= finish_at_ && in_flight_.load() == 0;
}

asio::awaitable<void> session::linger() {
    auto self = shared_from_this();
    asio::steady_timer timer(socket_.get_executor(), linger_timeout);
    char sink[16384];
    for (;;) {
        auto r = co_await (socket_.async_read_some(asio::buffer(sink), use_tuple) || timer.async_wait(use_tuple));
        if (r.index() == 1 || std::get<0>(std::get<0>(r))) break;  // the time is up, or the client is gone
    }
    boost::system::error_code ec;
    socket_.close(ec);
}

std::chrono::steady_clock::time_point session::read_deadline() const {
    if (in_message_) return message_start_ + ctx_.cfg.read_timeout;
    if (in_flight_.load() > 0) return clock_type::time_point::max();  // waiting on our answers is not idling
    return last_activity_ + ctx_.cfg.idle_timeout;
}

void session::message_started() {
    in_message_ = true;
    message_start_ = clock_type::now();
}

// ---- reading ----------------------------------------------------------------

// A plain read; the watchdog ends it when it outlives its deadline. (Racing
// the read against a timer with || would drop bytes a read had already taken
// in when the timer wins the race.)
asio::awaitable<std::tuple<boost::system::error_code, std::size_t>> session::read_some(asio::mutable_buffer b) {
    reading_ = true;
    if (finishing_) notify(writer_wakeup_);  // it may be done now
    auto result = co_await socket_.async_read_some(b, use_tuple);
    reading_ = false;
    received_ += std::get<1>(result);
    if (timed_out_) std::get<0>(result) = asio::error::timed_out;
    // Bytes a read took in as the connection closed are not a request: one
    // read now could no longer be answered.
    if (closed_ && !std::get<0>(result)) std::get<0>(result) = asio::error::operation_aborted;
    co_return result;
}

// Closes the connection when a read outlives its deadline (a client that
// trickles a message in, or says nothing, does not hold a connection) or a
// write outlives the write timeout (a client that does not take its answers).
//
// Nothing re-arms the timer as reads and writes come and go (a cancel and a
// wake-up per read and per write cost more than the rest of a small job's
// reading): it wakes at the nearest deadline, but at least every `tick`, the
// shortest timeout, and looks again. Every deadline set after the timer is
// armed is an event then or later plus a timeout of at least `tick`, so none
// can fall before the timer's wake-up.
asio::awaitable<void> session::watchdog() {
    const auto tick =
        std::max<clock_type::duration>(std::min({ctx_.cfg.read_timeout, ctx_.cfg.idle_timeout, ctx_.cfg.write_timeout}),
                                       std::chrono::milliseconds(10));
    while (!closed_) {
        const auto now = clock_type::now();
        const auto read_due = reading_ ? read_deadline() : clock_type::time_point::max();
        const auto write_due = writing_ ? write_start_ + ctx_.cfg.write_timeout : clock_type::time_point::max();
        if (now >= read_due || now >= write_due) {
            timed_out_ = true;
            log_debug("closing " + peer_ + ": " +
                      (now >= write_due ? "write timeout"
                       : in_message_    ? "read timeout"
                                        : "idle timeout"));
            close();
            break;
        }
        watchdog_timer_.expires_at(std::min({read_due, write_due, now + tick}));
        co_await watchdog_timer_.async_wait(use_tuple);
    }
}

asio::awaitable<session::read_status> session::fill(std::size_t bytes) {
    while (end_ - begin_ < bytes) {
        if (closed_) co_return read_status::failed;
        const std::size_t capacity = buffer_.size() - json_padding;
        if (capacity < bytes) {
            // Grow, keeping the unread bytes at the front, within the receive budget.
            const std::size_t grown = std::max(bytes, std::min(capacity * 2, ctx_.cfg.max_message_bytes));
            if (!buffer_lease_.grow_to(ctx_.receiving, grown - initial_buffer)) co_return read_status::over_budget;
            host_buffer bigger(grown + json_padding);
            std::memcpy(bigger.data(), buf() + begin_, end_ - begin_);
            end_ -= begin_;
            begin_ = 0;
            buffer_ = std::move(bigger);
        } else if (capacity - begin_ < bytes || end_ == capacity) {
            std::memmove(buf(), buf() + begin_, end_ - begin_);
            end_ -= begin_;
            begin_ = 0;
        }
        const std::size_t room = buffer_.size() - json_padding - end_;
        auto [ec, n] = co_await read_some(asio::buffer(buf() + end_, room));
        if (ec) {
            if (ec != asio::error::eof) log_debug("closing " + peer_ + ": read failed: " + ec.message());
            co_return ec == asio::error::eof ? read_status::eof : read_status::failed;
        }
        end_ += n;
        ctx_.metrics.add_bytes_in(n);
        // Not last_activity_: whitespace between messages is not activity,
        // or a byte a minute would hold a connection forever.
    }
    co_return read_status::ok;
}

asio::awaitable<session::read_status> session::read_exact(std::byte* dst, std::size_t bytes) {
    const std::size_t buffered = std::min(bytes, end_ - begin_);
    if (buffered > 0) std::memcpy(dst, buf() + begin_, buffered);  // dst is null for an empty mesh's sections
    begin_ += buffered;
    std::size_t got = buffered;
    while (got < bytes) {
        if (closed_) co_return read_status::failed;
        auto [ec, n] = co_await read_some(asio::buffer(dst + got, bytes - got));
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
    while (bytes > 0) {
        const std::size_t buffered = static_cast<std::size_t>(std::min<std::uint64_t>(bytes, end_ - begin_));
        begin_ += buffered;
        bytes -= buffered;
        if (bytes == 0) break;
        begin_ = end_ = 0;
        const std::size_t want =
            static_cast<std::size_t>(std::min<std::uint64_t>(bytes, buffer_.size() - json_padding));
        if (co_await fill(want) != read_status::ok) co_return read_status::failed;
    }
    co_return read_status::ok;
}

asio::awaitable<void> session::wait_for_slot() {
    while (!closed_ && in_flight_.load() >= ctx_.cfg.max_in_flight) {
        reader_wakeup_.expires_at(clock_type::time_point::max());
        co_await reader_wakeup_.async_wait(use_tuple);
    }
}

asio::awaitable<void> session::read_loop() {
    read_status status = read_status::ok;
    while (status == read_status::ok && !closed_) {
        co_await wait_for_slot();
        while (begin_ < end_ && is_space(buf()[begin_])) ++begin_;
        if (begin_ == end_) {
            begin_ = end_ = 0;
            status = co_await fill(1);
            continue;
        }
        message_started();
        bool binary_frame = false;
        if (binary::starts_frame(static_cast<unsigned char>(buf()[begin_]))) {
            // 'F' could begin garbage on a JSON connection: only the whole magic means binary.
            status = co_await fill(std::min<std::size_t>(binary::magic.size(), ctx_.cfg.max_message_bytes));
            if (status == read_status::eof) status = read_status::ok;  // a lone trailing 'F': treat as a line
            binary_frame = end_ - begin_ >= binary::magic.size() &&
                           std::memcmp(buf() + begin_, binary::magic.data(), binary::magic.size()) == 0;
        }
        if (status == read_status::ok) status = binary_frame ? co_await read_binary_frame() : co_await read_json_line();
        if (status == read_status::over_budget) status = read_status::failed;  // answered where it can be
        in_message_ = false;
        shrink_buffer();
        last_activity_ = clock_type::now();
    }
    reading_done_ = true;
    if (status == read_status::failed) {
        close();
    } else {
        notify(writer_wakeup_);  // the writer closes once every answer is out
    }
}

asio::awaitable<session::read_status> session::read_json_line() {
    std::size_t scanned = 0;  // bytes after begin_ known to hold no '\n' (fill() may move begin_)
    for (;;) {
        const std::size_t scan = begin_ + scanned;
        const void* nl = std::memchr(buf() + scan, '\n', end_ - scan);
        if (nl != nullptr || peer_done_) {
            const std::size_t pos = nl ? static_cast<std::size_t>(static_cast<const char*>(nl) - buf()) : end_;
            std::size_t len = pos - begin_;
            if (len > 0 && buf()[begin_ + len - 1] == '\r') --len;
            const std::string_view line(buf() + begin_, len);
            begin_ = nl ? pos + 1 : end_;
            ++in_flight_;
            if (line.size() >= server_context::offload_bytes) {
                // Decode off the I/O thread; the old buffer and its share of
                // the receive budget go with the task.
                auto owned = std::make_shared<host_buffer>(std::move(buffer_));
                auto lease = std::make_shared<budget_lease>(std::move(buffer_lease_));
                const std::size_t rest = end_ - begin_;
                if (rest > initial_buffer) (void)buffer_lease_.grow_to(ctx_.receiving, rest - initial_buffer);
                host_buffer fresh(std::max(initial_buffer, rest) + json_padding);
                std::memcpy(fresh.data(), owned->as<char>() + begin_, rest);
                end_ = rest;
                begin_ = 0;
                buffer_ = std::move(fresh);
                asio::post(ctx_.codec_pool, [owned, line, reply = make_reply(wire_encoding::json, lease),
                                             ready = ctx_.handler.state() == service_state::ready,
                                             this] { ctx_.handler.handle_json(line, true, reply, ready); });
            } else {
                ctx_.handler.handle_json(line, true, make_reply(wire_encoding::json));
            }
            co_return peer_done_ ? read_status::eof : read_status::ok;
        }
        scanned = end_ - begin_;
        const bool too_long = end_ - begin_ >= ctx_.cfg.max_message_bytes;
        const read_status st = too_long ? read_status::ok : co_await fill(end_ - begin_ + 1);
        if (too_long || st == read_status::over_budget) {
            // Drop the line up to its newline, answer, and carry on.
            const std::string id = leading_id(std::string_view(buf() + begin_, end_ - begin_));
            std::uint64_t dropped = 0;
            if (co_await drop_line(dropped) != read_status::ok) co_return read_status::failed;
            ++in_flight_;
            answer_now(wire_encoding::json,
                       request_handler::failure(id, too_long ? error(error_code::too_large, "",
                                                                     "the line is " + std::to_string(dropped) +
                                                                         " bytes, over the limit of " +
                                                                         std::to_string(ctx_.cfg.max_message_bytes))
                                                             : receive_budget_error(ctx_.receiving)));
            co_return read_status::ok;
        }
        if (st == read_status::eof && end_ > begin_) {
            peer_done_ = true;  // a last line without '\n': answer it, then stop reading
            continue;
        }
        if (st != read_status::ok) co_return st;
    }
}

asio::awaitable<session::read_status> session::drop_line(std::uint64_t& dropped) {
    dropped = end_ - begin_;
    begin_ = end_ = 0;
    for (;;) {
        if (co_await fill(1) != read_status::ok) co_return read_status::failed;
        const void* end_of_line = std::memchr(buf() + begin_, '\n', end_ - begin_);
        if (end_of_line) {
            const auto pos = static_cast<std::size_t>(static_cast<const char*>(end_of_line) - buf());
            dropped += pos - begin_;
            begin_ = pos + 1;
            co_return read_status::ok;
        }
        dropped += end_ - begin_;
        begin_ = end_ = 0;
    }
}

// After each message: a buffer grown past the initial size goes back, with
// its share of the receive budget, as soon as what is unread fits the
// initial one (an idle connection holds no budget for bytes it is not
// receiving). Buffers come from a pool, so a regrowth is cheap.
void session::shrink_buffer() {
    if (buffer_.size() <= initial_buffer + json_padding || end_ - begin_ > initial_buffer) return;
    host_buffer small(initial_buffer + json_padding);
    std::memcpy(small.data(), buf() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
    buffer_ = std::move(small);
    buffer_lease_.reset();
}

asio::awaitable<session::read_status> session::read_binary_frame() {
    // Any end of the stream inside a frame is a client that vanished mid-request.
    if (co_await fill(binary::header_bytes) != read_status::ok) co_return read_status::failed;
    binary::header h;
    std::vector<binary::section> sections;
    std::optional<error> unreadable;
    try {
        h = binary::parse_header(std::span<const unsigned char, binary::header_bytes>(
            reinterpret_cast<const unsigned char*>(buf() + begin_), binary::header_bytes));
        begin_ += binary::header_bytes;
    } catch (const error& e) {
        unreadable = e;
    }
    if (!unreadable) {
        const std::size_t table = h.section_count * binary::section_entry_bytes;
        if (co_await fill(table) != read_status::ok) co_return read_status::failed;
        sections = binary::parse_sections(
            std::span<const unsigned char>(reinterpret_cast<const unsigned char*>(buf() + begin_), table),
            h.section_count);
        begin_ += table;
    } else {
        // A header we cannot read: the stream cannot be resynchronized.
        ++in_flight_;
        answer_now(wire_encoding::binary, request_handler::failure("null", *unreadable));
        log_debug(std::string("closing ") + peer_ + " after its answer: " + unreadable->what());
        co_return read_status::eof;
    }

    std::uint64_t payload = 0;
    for (const auto& s : sections) payload = saturating_add(payload, s.bytes);
    const std::uint64_t total = saturating_add(
        binary::header_bytes + sections.size() * binary::section_entry_bytes + h.envelope_bytes, payload);

    ++in_flight_;
    std::optional<error> refusal;
    binary_layout layout;
    if (total > ctx_.cfg.max_message_bytes) {
        refusal = error(error_code::too_large, "",
                        "the frame declares " + std::to_string(total) + " bytes, over the limit of " +
                            std::to_string(ctx_.cfg.max_message_bytes));
    } else {
        try {
            layout = check_binary_request(sections, ctx_.handler.limits());
        } catch (const error& e) {
            refusal = e;
        }
    }
    if (refusal) {
        // Read the envelope for the id when it is small, answer, skip the rest
        // (answered first, a client that reads the answer can stop sending).
        std::string id = "null";
        std::uint64_t rest = saturating_add(h.envelope_bytes, payload);
        if (h.envelope_bytes <= max_id_envelope) {
            const read_status st = co_await fill(h.envelope_bytes);
            if (st == read_status::ok) {
                id = peek_id(std::string_view(buf() + begin_, h.envelope_bytes));
                begin_ += h.envelope_bytes;
                rest = payload;
            } else if (st != read_status::over_budget) {
                co_return read_status::failed;
            }
        }
        answer_now(wire_encoding::binary, request_handler::failure(id, *refusal));
        if (co_await skip(rest) != read_status::ok) co_return read_status::failed;
        co_return read_status::ok;
    }

    // The mesh's bytes count against the receive budget from here until the
    // job is answered; a big envelope's while it is buffered.
    auto lease = std::make_shared<budget_lease>();
    const read_status envelope_status = co_await fill(h.envelope_bytes);
    if (envelope_status == read_status::over_budget || !lease->grow_to(ctx_.receiving, payload)) {
        const std::string id = envelope_status == read_status::ok
                                   ? peek_id(std::string_view(buf() + begin_, h.envelope_bytes))
                                   : leading_id(std::string_view(buf() + begin_, end_ - begin_));
        answer_now(wire_encoding::binary, request_handler::failure(id, receive_budget_error(ctx_.receiving)));
        if (co_await skip(saturating_add(h.envelope_bytes, payload)) != read_status::ok) co_return read_status::failed;
        co_return read_status::ok;
    }
    if (envelope_status != read_status::ok) co_return read_status::failed;
    std::string envelope(buf() + begin_, h.envelope_bytes);
    begin_ += h.envelope_bytes;

    // Without the server's token, the sections are skipped unread.
    std::optional<error> denied;
    try {
        check_token(envelope, ctx_.handler.limits());
    } catch (const error& e) {
        denied = e;
    }
    if (denied) {
        answer_now(wire_encoding::binary, request_handler::failure(peek_id(envelope), *denied));
        if (co_await skip(payload) != read_status::ok) co_return read_status::failed;
        co_return read_status::ok;
    }

    mesh m;
    bool out_of_memory = false;
    try {
        m = mesh::allocate(layout.vertices, layout.colors);
    } catch (const std::bad_alloc&) {
        out_of_memory = true;
    }
    if (out_of_memory) {
        answer_now(wire_encoding::binary,
                   request_handler::failure(peek_id(envelope),
                                            error(error_code::too_large, "", "out of memory for the mesh")));
        if (co_await skip(payload) != read_status::ok) co_return read_status::failed;
        co_return read_status::ok;
    }
    // The arrays go straight into the buffers the kernel reads.
    for (const auto& s : sections) {
        host_buffer& dst = s.kind == binary::section_kind::positions ? m.positions
                           : s.kind == binary::section_kind::normals ? m.normals
                                                                     : m.colors;
        if (co_await read_exact(dst.data(), static_cast<std::size_t>(s.bytes)) != read_status::ok) {
            co_return read_status::failed;
        }
    }
    if (layout.vertices >= server_context::offload_vertices) {
        auto env = std::make_shared<std::string>(std::move(envelope));
        auto owned = std::make_shared<mesh>(std::move(m));
        asio::post(ctx_.codec_pool, [env, owned, reply = make_reply(wire_encoding::binary, lease),
                                     ready = ctx_.handler.state() == service_state::ready,
                                     this] { ctx_.handler.handle_binary(*env, std::move(*owned), reply, ready); });
    } else {
        ctx_.handler.handle_binary(envelope, std::move(m), make_reply(wire_encoding::binary, lease));
    }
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
            asio::post(self->socket_.get_executor(), [self, encoding, received, lease, r = std::move(r)]() mutable {
                self->on_response(encoding, received, std::move(r), std::move(lease));
            });
        });
    };
}

void session::answer_now(wire_encoding encoding, response&& r) { make_reply(encoding)(std::move(r)); }

void session::on_response(wire_encoding encoding, clock_type::time_point received, response&& r,
                          std::shared_ptr<budget_lease> lease) {
    const double seconds = std::chrono::duration<double>(clock_type::now() - received).count();
    ctx_.metrics.record(r.op, r.ok, r.code, seconds);
    if (r.ok && r.op == op_kind::light) ctx_.metrics.record_job(r.vertices, r.stats);
    if (ctx_.cfg.log_requests) {
        log_info("request peer=" + peer_ + " id=" + r.id + " op=" + std::string(to_string(r.op)) +
                 " encoding=" + (encoding == wire_encoding::json ? "json" : "binary") +
                 " outcome=" + (r.ok ? std::string("ok") : std::string(to_string(r.code))) +
                 " vertices=" + std::to_string(r.vertices) + " batch=" + std::to_string(r.stats.batch_size) +
                 " queue_us=" + std::to_string(r.stats.queue_us) + " compute_us=" + std::to_string(r.stats.compute_us) +
                 " total_us=" + std::to_string(static_cast<long long>(seconds * 1e6)) +
                 (r.ok ? "" : " message=\"" + escape_control(r.message) + "\""));
    }
    if (closed_) {
        --in_flight_;
        return;
    }
    auto rp = std::make_shared<response>(std::move(r));
    auto encode = [encoding, rp, lease] {
        outgoing m;
        m.op = rp->op;
        m.lease = lease;
        if (encoding == wire_encoding::json && rp->vertices >= server_context::offload_vertices) {
            // Tens of megabytes of text: pooled memory, no zero-fill.
            auto text = std::make_shared<json_text>(encode_json_response_pooled(*rp));
            m.sections = {text->bytes()};
            m.keep = std::move(text);
        } else if (encoding == wire_encoding::json) {
            m.head = encode_json_response(*rp);
        } else {
            binary_message b = encode_binary_response(*rp);
            m.head = std::move(b.head);
            m.sections = std::move(b.sections);
            m.keep = rp;
        }
        return m;
    };
    if (encoding == wire_encoding::json && rp->vertices >= server_context::offload_vertices) {
        asio::post(ctx_.codec_pool, [self = shared_from_this(), encode] {
            outgoing m = encode();
            asio::post(self->socket_.get_executor(),
                       [self, m = std::move(m)]() mutable { self->enqueue(std::move(m)); });
        });
        return;
    }
    enqueue(encode());
}

void session::enqueue(outgoing&& m) {
    if (closed_) {
        --in_flight_;
        return;
    }
    queue_.push_back(std::move(m));
    notify(writer_wakeup_);
}

asio::awaitable<void> session::write_loop() {
    std::vector<asio::const_buffer> buffers;
    while (!closed_) {
        if (finishing_ && clock_type::now() >= finish_deadline_) break;  // finish() gives up (a flood)
        if (queue_.empty()) {
            if (reading_done_ && in_flight_.load() == 0) break;  // every request answered
            if (finished()) break;
            writer_wakeup_.expires_at(finishing_ ? finish_deadline_ : clock_type::time_point::max());
            co_await writer_wakeup_.async_wait(use_tuple);
            continue;
        }
        outgoing m = std::move(queue_.front());
        queue_.pop_front();
        buffers.clear();
        buffers.push_back(asio::buffer(m.head));
        for (const auto& s : m.sections) buffers.push_back(asio::buffer(s.data(), s.size()));
        writing_ = true;
        write_start_ = clock_type::now();
        const auto [ec, written] = co_await asio::async_write(socket_, buffers, use_tuple);
        writing_ = false;
        if (timed_out_) break;  // the watchdog closed the connection: a write timeout
        if (ec) {
            log_debug("closing " + peer_ + ": write failed: " + ec.message());
            break;
        }
        ctx_.metrics.add_bytes_out(written);
        last_activity_ = clock_type::now();
        --in_flight_;  // at 0, the idle clock starts from last_activity_
        notify(reader_wakeup_);
    }
    close_now();  // on the strand: no request can be read between the check above and the close
}

}  // namespace fflight::server
