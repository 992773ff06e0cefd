// fflight bench: a load generator in the manner of wrk2 and Triton's
// perf_analyzer. Closed loop (--concurrency: each connection keeps one job
// in flight) or open loop at a constant rate (--rate: job k is due at
// start + k/R, and its latency counts from then, so a stalling server shows
// instead of hiding behind a slower send rate: wrk2's correction of
// coordinated omission; the uncorrected figure is reported too).
//
// One I/O thread, requests encoded once and only their id patched, responses
// read without decoding the colors: the client shares the machine with the
// server and reports its own CPU use.
//
// A connection that fails while there is load to send is reopened, as wrk
// does: its jobs in flight count as errors, it reconnects to the same
// address after a short backoff (through a load balancer that lands on a
// healthy server), and the run keeps its concurrency. The report counts the
// reconnections. A connection that cannot be opened at the start, or not
// reopened within --timeout, is given up.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <deque>
#include <iostream>
#include <map>
#include <memory>
#include <unordered_map>

#include <boost/asio.hpp>
#include <boost/asio/experimental/awaitable_operators.hpp>
#include <nlohmann/json.hpp>

#include "command_line.hpp"
#include "commands.hpp"
#include "connection.hpp"
#include "fflight/benchmark_scene.hpp"
#include "fflight/job_codec.hpp"
#include "histogram.hpp"
#include "progress.hpp"

namespace fflight::client {

namespace {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using clock_type = std::chrono::steady_clock;
using namespace asio::experimental::awaitable_operators;
constexpr auto use_tuple = asio::as_tuple(asio::use_awaitable);

constexpr std::size_t id_digits = 12;

// The request, encoded once, with the place of its id's digits.
struct request_template {
    std::string head;                                  // JSON line, or binary head (header, table, envelope)
    std::vector<std::span<const std::byte>> sections;  // binary only
    std::size_t id_at = 0;                             // offset of the id digits in head
    std::size_t bytes = 0;

    void stamp(std::string& out, std::uint64_t id) const {
        out = head;
        char* p = out.data() + id_at + id_digits;
        for (std::size_t i = 0; i < id_digits; ++i) {
            *--p = static_cast<char>('0' + id % 10);
            id /= 10;
        }
    }
};

request_template make_template(const job& j, bool binary, std::string_view token) {
    const std::string placeholder = "\"b" + std::string(id_digits, '0') + "\"";
    request_template t;
    if (binary) {
        binary_message m = encode_binary_request(placeholder, j, token);
        t.head = std::move(m.head);
        t.sections = std::move(m.sections);
    } else {
        t.head = encode_json_request(placeholder, j, token);
    }
    t.id_at = t.head.find(placeholder) + 2;
    t.bytes = t.head.size();
    for (const auto& s : t.sections) t.bytes += s.size();
    return t;
}

// What the report is made of.
struct tally {
    histogram corrected, uncorrected;  // nanoseconds
    std::uint64_t jobs = 0, bytes_out = 0, bytes_in = 0;
    std::map<std::string, std::uint64_t> errors;
    double queue_us = 0, compute_us = 0, batch = 0;  // sums over ok jobs
    std::uint64_t reconnects = 0;                    // connections reopened after one failed
};

struct settings {
    std::vector<server_address> servers;
    bool open_loop = false;
    double rate = 0;
    std::size_t connections = 1;
    double duration_s = 10, warmup_s = 1;
    std::uint64_t requests = 0;  // 0: by duration
    std::chrono::milliseconds timeout{30000};
};

// The fields of a response the bench needs, without decoding the colors.
struct reply_summary {
    std::uint64_t id = 0;
    bool ok = false;
    std::string code;
    job_stats stats;
};

std::uint64_t id_from(std::string_view text) {
    // {"id":"b000000000123",...
    const auto at = text.find("\"b");
    if (at == std::string_view::npos || at + 2 + id_digits > text.size()) return UINT64_MAX;
    std::uint64_t id = 0;
    for (std::size_t i = 0; i < id_digits; ++i) id = id * 10 + static_cast<std::uint64_t>(text[at + 2 + i] - '0');
    return id;
}

std::uint64_t number_after(std::string_view text, std::string_view key) {
    const auto at = text.rfind(key);
    if (at == std::string_view::npos) return 0;
    return std::strtoull(text.data() + at + key.size(), nullptr, 10);
}

// From a response's first bytes (id, ok) and last bytes (stats, or the
// error's code: error responses are short, so the tail holds all of them).
reply_summary summarize(std::string_view head, std::string_view tail) {
    reply_summary r;
    r.id = id_from(head.substr(0, 64));
    r.ok = head.substr(0, 64).find("\"ok\":true") != std::string_view::npos;
    if (r.ok) {
        const std::string_view end = tail.substr(tail.size() > 400 ? tail.size() - 400 : 0);
        r.stats.queue_us = number_after(end, "\"queue_us\":");
        r.stats.compute_us = number_after(end, "\"compute_us\":");
        r.stats.batch_size = number_after(end, "\"batch_size\":");
    } else {
        constexpr std::string_view key = "\"code\":\"";
        const auto at = tail.find(key);
        r.code = at == std::string_view::npos
                     ? "unreadable_error"
                     : std::string(tail.substr(at + key.size(), tail.find('"', at + key.size()) - at - key.size()));
    }
    return r;
}

class bench {
  public:
    bench(settings s, request_template t) : s_(std::move(s)), t_(std::move(t)) {}

    tally run(bool live) {
        live_ = live;
        start_ = clock_type::now();
        measure_from_ = start_ + to_duration(s_.warmup_s);
        stop_at_ = s_.requests ? clock_type::time_point::max() : measure_from_ + to_duration(s_.duration_s);
        for (std::size_t c = 0; c < s_.connections; ++c) {
            auto conn = std::make_shared<channel>(io_, s_.servers[c % s_.servers.size()]);
            channels_.push_back(conn);
            asio::co_spawn(io_, run_channel(conn), asio::detached);
        }
        if (s_.open_loop) asio::co_spawn(io_, schedule(), asio::detached);
        asio::co_spawn(io_, report_progress(), asio::detached);
        rusage before{};
        getrusage(RUSAGE_SELF, &before);
        io_.run();
        rusage after{};
        getrusage(RUSAGE_SELF, &after);
        const auto cpu = [](const rusage& u) {
            return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
                   static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e6;
        };
        cpu_seconds_ = cpu(after) - cpu(before);
        wall_seconds_ = std::chrono::duration<double>(clock_type::now() - start_).count();
        if (live_) std::fputs("\r\033[K", stderr);
        return result_;
    }

    double measured_seconds() const { return std::chrono::duration<double>(measured_end_ - measure_from_).count(); }
    // The client's CPU use over the whole run (warm-up and the wait for the
    // last answers included, as its CPU time is), in cores.
    double cpu_cores() const { return wall_seconds_ > 0 ? cpu_seconds_ / wall_seconds_ : 0.0; }

  private:
    struct pending {
        clock_type::time_point intended, sent;
    };
    // One of the bench's connections, over the life of the run: reopened
    // when it fails while there is load to send.
    struct channel {
        channel(asio::io_context& io, server_address a) : wakeup(io), address(std::move(a)) {
            wakeup.expires_at(clock_type::time_point::max());
        }
        std::shared_ptr<tcp::socket> socket;  // the current connection, while connected
        asio::steady_timer wakeup;
        server_address address;
        std::deque<std::pair<std::uint64_t, clock_type::time_point>> queue;  // open loop: id, intended time
        std::unordered_map<std::uint64_t, pending> in_flight;
        bool alive = true;             // false once done or given up
        bool connected = false;        // `socket` is open
        std::uint64_t generation = 0;  // counts the connections opened
        std::uint64_t answered = 0;    // responses on the current connection
    };

    static constexpr auto first_backoff = std::chrono::milliseconds(10);
    static constexpr auto pacing_tick = std::chrono::microseconds(250);  // the open loop's clock
    static constexpr auto max_backoff = std::chrono::milliseconds(500);

    static clock_type::duration to_duration(double seconds) {
        return std::chrono::duration_cast<clock_type::duration>(std::chrono::duration<double>(seconds));
    }

    bool issuing(clock_type::time_point now) const {
        if (stopping_) return false;
        if (s_.requests) return issued_ < s_.requests + warmup_requests();
        return now < stop_at_;
    }
    std::uint64_t warmup_requests() const { return 0; }

    bool measured(clock_type::time_point intended) const { return intended >= measure_from_ && intended < stop_at_; }

    // Whether a channel has work that a new connection would carry.
    bool wants_connection(const channel& c) const {
        if (stopping_ || !c.alive) return false;
        if (s_.open_loop) return !c.queue.empty() || !stop_issuing_;
        return issuing(clock_type::now());
    }

    void record(const reply_summary& r, const pending& p, clock_type::time_point now, std::size_t bytes_in) {
        if (!measured(p.intended)) return;
        measured_end_ = std::max(measured_end_, now);
        result_.bytes_in += bytes_in;
        if (r.ok) {
            ++result_.jobs;
            result_.corrected.record(static_cast<std::uint64_t>((now - p.intended).count()));
            result_.uncorrected.record(static_cast<std::uint64_t>((now - p.sent).count()));
            result_.queue_us += static_cast<double>(r.stats.queue_us);
            result_.compute_us += static_cast<double>(r.stats.compute_us);
            result_.batch += static_cast<double>(r.stats.batch_size);
        } else {
            ++result_.errors[r.code];
        }
        check_done();
    }

    void check_done() {
        if (s_.requests && result_.jobs + error_count() >= s_.requests) stop();
    }

    std::uint64_t error_count() const {
        std::uint64_t n = 0;
        for (const auto& [code, count] : result_.errors) n += count;
        return n;
    }

    void stop() {
        if (stopping_) return;
        stopping_ = true;
        for (auto& c : channels_) c->wakeup.cancel();
    }

    // The connection `generation` of `c` has failed (or timed out): its jobs
    // in flight count as `why`, and the socket is closed. The channel lives
    // on; its writer decides whether to reconnect.
    void lose(channel& c, std::uint64_t generation, const std::string& why) {
        if (!c.connected || c.generation != generation) return;
        c.connected = false;
        for (const auto& [id, p] : c.in_flight) {
            if (measured(p.intended)) ++result_.errors[why];
        }
        c.in_flight.clear();
        boost::system::error_code ec;
        c.socket->close(ec);
        c.socket.reset();
        c.wakeup.cancel();
        check_done();
    }

    // The channel is done: its jobs still queued (open loop) count as `why`.
    void retire(channel& c, const std::string& why) {
        if (!c.alive) return;
        lose(c, c.generation, why);
        c.alive = false;
        for (const auto& [id, intended] : c.queue) {
            if (measured(intended)) ++result_.errors[why];
        }
        c.queue.clear();
        c.wakeup.cancel();
        check_done();
        if (std::all_of(channels_.begin(), channels_.end(), [](const auto& ch) { return !ch->alive; })) stop();
    }

    // The open loop's clock: job k is due at start + k / rate. It ticks at
    // most every pacing_tick: a job due between two ticks goes out at the
    // next one, never early, its latency counted from its due time all the
    // same. (A timer per job at 10,000 jobs/s cost the client more than its
    // sends: each re-arms the reactor's timerfd, two system calls. wrk2's
    // clock ticks by the millisecond.)
    asio::awaitable<void> schedule() {
        asio::steady_timer timer(io_);
        const double interval = 1.0 / s_.rate;
        auto tick = clock_type::time_point::min();
        for (std::uint64_t k = 0;; ++k) {
            const auto due = start_ + to_duration(static_cast<double>(k) * interval);
            if (!issuing(due)) break;
            if (due > tick) {
                tick = std::max(due, clock_type::now() + pacing_tick);
                timer.expires_at(tick);
                co_await timer.async_wait(use_tuple);
            }
            // Round-robin over the channels connected, else over those
            // reconnecting (the job waits in the queue, its latency running).
            channel* to = nullptr;
            for (std::size_t tries = 0; tries < channels_.size() && !to; ++tries) {
                channel& c = *channels_[(k + tries) % channels_.size()];
                if (c.alive && c.connected) to = &c;
            }
            for (std::size_t tries = 0; tries < channels_.size() && !to; ++tries) {
                channel& c = *channels_[(k + tries) % channels_.size()];
                if (c.alive) to = &c;
            }
            if (!to) break;
            to->queue.emplace_back(next_id_++, due);
            to->wakeup.cancel();
            ++issued_;
        }
        stop_issuing_ = true;
        for (auto& c : channels_) c->wakeup.cancel();
    }

    // Opens a connection to the channel's address; the error's text when it cannot.
    asio::awaitable<std::string> connect(channel& c, std::shared_ptr<tcp::socket>& socket) {
        tcp::resolver resolver(io_);
        auto [rec, endpoints] =
            co_await resolver.async_resolve(c.address.host, std::to_string(c.address.port), use_tuple);
        if (rec) co_return "resolve " + c.address.to_string() + ": " + rec.message();
        auto s = std::make_shared<tcp::socket>(io_);
        auto [cec, ep] = co_await asio::async_connect(*s, endpoints, use_tuple);
        if (cec) co_return "connect " + c.address.to_string() + ": " + cec.message();
        boost::system::error_code ec;
        s->set_option(tcp::no_delay(true), ec);
        socket = std::move(s);
        co_return std::string();
    }

    // Waits on the channel's timer until `until` or a wake-up.
    asio::awaitable<void> nap(channel& c, clock_type::time_point until) {
        c.wakeup.expires_at(until);
        co_await c.wakeup.async_wait(use_tuple);
    }

    asio::awaitable<void> run_channel(std::shared_ptr<channel> c) {
        auto backoff = std::chrono::duration_cast<clock_type::duration>(first_backoff);
        // Since when the channel has had no connection that answered: it
        // gives up reconnecting after --timeout of that.
        auto unproductive_since = clock_type::now();
        bool ever_connected = false;
        const auto give_up = [&](const std::string& error) {
            std::cerr << "fflight bench: gave up reconnecting to " << c->address.to_string() << " after "
                      << static_cast<double>(s_.timeout.count()) / 1000.0 << " s: " << error << "\n";
            retire(*c, "connection_error");
        };
        while (c->alive) {
            if (ever_connected && !wants_connection(*c)) break;
            std::shared_ptr<tcp::socket> socket;
            const std::string error = co_await connect(*c, socket);
            if (!socket) {
                if (!ever_connected) {  // nothing there at the start: give up at once
                    if (!reported_connect_error_) std::cerr << "fflight bench: " << error << "\n";
                    reported_connect_error_ = true;
                    retire(*c, "connection_error");
                    co_return;
                }
                const auto now = clock_type::now();
                if (now - unproductive_since >= s_.timeout) co_return give_up(error);
                co_await nap(*c, now + backoff);
                backoff = std::min<clock_type::duration>(2 * backoff, max_backoff);
                continue;
            }
            if (ever_connected) ++result_.reconnects;
            ever_connected = true;
            c->socket = socket;
            c->connected = true;
            c->answered = 0;
            const std::uint64_t generation = ++c->generation;
            asio::co_spawn(io_, read_responses(c, socket, generation), asio::detached);

            if (co_await send_jobs(*c, *socket, generation)) break;  // all sent
            // The connection failed. One that had answered is reopened at
            // once; one that failed before answering, after a growing pause.
            if (!wants_connection(*c)) break;
            if (!reported_reconnect_) {
                reported_reconnect_ = true;
                if (live_) std::fputs("\r\033[K", stderr);
                std::cerr << "fflight bench: a connection to " << c->address.to_string()
                          << " failed; reconnecting (its jobs in flight count as errors)\n";
            }
            const auto now = clock_type::now();
            if (c->answered > 0) {
                unproductive_since = now;
                backoff = std::chrono::duration_cast<clock_type::duration>(first_backoff);
            } else {
                if (now - unproductive_since >= s_.timeout) co_return give_up("the connection closed before answering");
                co_await nap(*c, now + backoff);
                backoff = std::min<clock_type::duration>(2 * backoff, max_backoff);
            }
        }
        // Let the answers to what was sent arrive, then close.
        const auto deadline = clock_type::now() + s_.timeout;
        while (c->connected && !c->in_flight.empty() && clock_type::now() < deadline) co_await nap(*c, deadline);
        if (c->connected && !c->in_flight.empty()) lose(*c, c->generation, "timeout");
        retire(*c, "connection_error");
    }

    // Sends the channel's jobs on connection `generation`: true when there is
    // nothing more to send, false when the connection failed.
    asio::awaitable<bool> send_jobs(channel& c, tcp::socket& socket, std::uint64_t generation) {
        std::string request;
        std::vector<asio::const_buffer> buffers;
        const auto up = [&] { return c.connected && c.generation == generation; };
        while (up()) {
            std::uint64_t id;
            clock_type::time_point intended;
            if (s_.open_loop) {
                if (c.queue.empty()) {
                    if (stop_issuing_ || stopping_) co_return true;
                    co_await nap(c, clock_type::time_point::max());
                    continue;
                }
                std::tie(id, intended) = c.queue.front();
                c.queue.pop_front();
            } else {
                if (!c.in_flight.empty()) {  // closed loop: one job at a time
                    // At the end, the answer still due is awaited by the caller, up to --timeout.
                    if (!issuing(clock_type::now())) co_return true;
                    co_await nap(c, stop_at_);
                    continue;
                }
                intended = clock_type::now();
                if (!issuing(intended)) co_return true;
                id = next_id_++;
                ++issued_;
            }
            t_.stamp(request, id);
            buffers.clear();
            buffers.push_back(asio::buffer(request));
            for (const auto& s : t_.sections) buffers.push_back(asio::buffer(s.data(), s.size()));
            c.in_flight[id] = {intended, clock_type::now()};
            auto [ec, n] = co_await asio::async_write(socket, buffers, use_tuple);
            if (ec) {
                lose(c, generation, "connection_error");
                co_return false;
            }
            if (measured(intended)) result_.bytes_out += n;
        }
        co_return false;
    }

    // Reads responses through one fixed buffer, keeping only what the
    // report needs: a binary frame's envelope, a JSON line's first and last
    // bytes (id and ok at the start, stats at the end). The colors stream
    // through without being stored: the bench shares the machine with the
    // server, and must not spend it copying 16 MB responses.
    asio::awaitable<void> read_responses(std::shared_ptr<channel> c, std::shared_ptr<tcp::socket> socket,
                                         std::uint64_t generation) {
        constexpr std::size_t buffer_bytes = 1 << 20, head_bytes = 128, tail_bytes = 512;
        std::unique_ptr<char[]> storage(new char[buffer_bytes]);
        char* buf = storage.get();
        std::size_t begin = 0, end = 0;
        // Makes `want` bytes (at most buffer_bytes) available at buf + begin.
        auto fill = [&](std::size_t want) -> asio::awaitable<bool> {
            while (end - begin < want) {
                if (buffer_bytes - begin < want) {
                    std::memmove(buf, buf + begin, end - begin);
                    end -= begin;
                    begin = 0;
                }
                auto [ec, n] = co_await socket->async_read_some(asio::buffer(buf + end, buffer_bytes - end), use_tuple);
                if (ec) co_return false;
                end += n;
            }
            co_return true;
        };
        // Drops `bytes` of the stream.
        auto skip = [&](std::uint64_t bytes) -> asio::awaitable<bool> {
            while (bytes > 0) {
                const std::size_t here = static_cast<std::size_t>(std::min<std::uint64_t>(bytes, end - begin));
                begin += here;
                bytes -= here;
                if (bytes == 0) break;
                begin = end = 0;
                if (!co_await fill(1)) co_return false;
            }
            co_return true;
        };
        const auto up = [&] { return c->connected && c->generation == generation; };
        std::string head, tail;
        while (up()) {
            if (!co_await fill(1)) break;
            std::size_t bytes = 0;
            reply_summary r;
            if (buf[begin] == 'F') {  // a binary frame: keep the envelope, skip the sections
                if (!co_await fill(binary::header_bytes)) break;
                const binary::header h = binary::parse_header(std::span<const unsigned char, binary::header_bytes>(
                    reinterpret_cast<const unsigned char*>(buf + begin), binary::header_bytes));
                const std::size_t table = h.section_count * binary::section_entry_bytes;
                if (!co_await fill(binary::header_bytes + table + h.envelope_bytes)) break;
                const auto sections = binary::parse_sections(
                    std::span<const unsigned char>(reinterpret_cast<const unsigned char*>(buf + begin + 16), table),
                    h.section_count);
                std::uint64_t payload = 0;
                for (const auto& sec : sections) payload += sec.bytes;
                const std::string_view envelope(buf + begin + binary::header_bytes + table, h.envelope_bytes);
                r = summarize(envelope, envelope);
                bytes = binary::header_bytes + table + h.envelope_bytes + payload;
                begin += binary::header_bytes + table + h.envelope_bytes;
                if (!co_await skip(payload)) break;
            } else {  // a JSON line: its head, its tail, and the length in between
                head.clear();
                tail.clear();
                bool ended = false;
                while (!ended) {
                    const char* at = buf + begin;
                    const char* nl = static_cast<const char*>(std::memchr(at, '\n', end - begin));
                    const std::size_t take = nl ? static_cast<std::size_t>(nl - at) : end - begin;
                    if (head.size() < head_bytes) head.append(at, std::min(take, head_bytes - head.size()));
                    tail.append(at, take);
                    if (tail.size() > 2 * tail_bytes) tail.erase(0, tail.size() - tail_bytes);
                    bytes += take;
                    begin += take;
                    if (nl) {
                        ++begin;
                        ++bytes;
                        ended = true;
                    } else {
                        begin = end = 0;
                        if (!co_await fill(1)) co_return lose(*c, generation, "connection_error");
                    }
                }
                r = summarize(head, tail);
            }
            if (!up()) break;
            const auto now = clock_type::now();
            ++c->answered;
            const auto it = c->in_flight.find(r.id);
            if (it == c->in_flight.end()) {
                ++result_.errors["unmatched_response"];
                continue;
            }
            const pending p = it->second;
            c->in_flight.erase(it);
            record(r, p, now, bytes);
            c->wakeup.cancel();
        }
        lose(*c, generation, "connection_error");
    }

    asio::awaitable<void> report_progress() {
        asio::steady_timer timer(io_);
        std::uint64_t last_jobs = 0;
        for (int second = 1; !stopping_; ++second) {
            timer.expires_at(start_ + std::chrono::seconds(second));
            co_await timer.async_wait(use_tuple);
            if (!live_ || stopping_) continue;
            const std::uint64_t jobs = result_.jobs;
            const bool warming = clock_type::now() < measure_from_;
            std::fprintf(stderr, "\r\033[K[%3ds]%s %llu jobs/s, p50 %.2f ms, p99 %.2f ms, errors %llu", second,
                         warming ? " warming up," : "", static_cast<unsigned long long>(jobs - last_jobs),
                         static_cast<double>(result_.corrected.percentile(50)) / 1e6,
                         static_cast<double>(result_.corrected.percentile(99)) / 1e6,
                         static_cast<unsigned long long>(error_count()));
            std::fflush(stderr);
            last_jobs = jobs;
        }
    }

    settings s_;
    request_template t_;
    asio::io_context io_{1};
    std::vector<std::shared_ptr<channel>> channels_;
    clock_type::time_point start_, measure_from_, stop_at_, measured_end_{};
    std::uint64_t next_id_ = 0, issued_ = 0;
    bool stopping_ = false, stop_issuing_ = false, live_ = false, reported_connect_error_ = false,
         reported_reconnect_ = false;
    double cpu_seconds_ = 0, wall_seconds_ = 0;
    tally result_;
};

double ms(std::uint64_t ns) { return static_cast<double>(ns) / 1e6; }

}  // namespace

int bench_command(int argc, char** argv) {
    command_line cl(
        "bench", "[--server a:1,b:2] [--concurrency C | --rate R] [--duration S | --requests N] [options]",
        {{"--server", "HOST:PORT,...", "server(s); connections are spread over them", "127.0.0.1:7878"},
         {"--concurrency", "C", "closed loop: C connections, one job in flight each", "16"},
         {"--rate", "R",
          "open loop: R jobs per second (sent on a 0.25 ms clock, never early), latency from each job's due time", ""},
         {"--connections", "N", "open loop: connections the jobs are spread over", "16"},
         {"--duration", "SECONDS", "how long to measure", "10"},
         {"--requests", "N", "measure N jobs instead of a duration", ""},
         {"--warmup", "SECONDS", "load before measuring, not counted", "1"},
         {"--vertices", "N", "vertices per job (the benchmark scene)", "1000"},
         {"--lights", "L", "lights per job", "8"},
         {"--encoding", "json|binary", "the wire encoding", "binary"},
         {"--format", "float32|unorm8", "the color format asked for", "float32"},
         {"--timeout", "SECONDS", "for answers still due at the end, and to reopen a failed connection", "30"},
         {"--json", "", "print the report as JSON", ""},
         token_file_option()});
    if (!cl.parse(argc, argv, 2)) return 0;
    const std::string token = read_token(cl);
    settings s;
    s.servers = server_address::parse_list(cl.get("--server"));
    s.open_loop = cl.has("--rate");
    if (s.open_loop && cl.has("--concurrency")) throw usage_error("bench: --rate and --concurrency exclude each other");
    if (s.open_loop) {
        s.rate = cl.number("--rate");
        if (!(s.rate > 0)) throw usage_error("bench: --rate must be positive");
        s.connections = cl.count("--connections");
    } else {
        s.connections = cl.count("--concurrency");
    }
    if (s.connections == 0) throw usage_error("bench: at least one connection");
    s.duration_s = cl.number("--duration");
    s.warmup_s = cl.number("--warmup");
    if (cl.has("--requests")) s.requests = cl.count("--requests");
    s.timeout = std::chrono::milliseconds(static_cast<long long>(cl.number("--timeout") * 1000));
    const std::string encoding = cl.get("--encoding"), format = cl.get("--format");
    if (encoding != "json" && encoding != "binary")
        throw usage_error("bench: --encoding: '" + encoding + "' is not json or binary");
    if (format != "float32" && format != "unorm8")
        throw usage_error("bench: --format: '" + format + "' is not float32 or unorm8");

    const std::size_t vertices = cl.count("--vertices"), lights = cl.count("--lights");
    job j = benchmark_job(vertices, lights);
    if (format == "unorm8") j.scene.output.format = color_format::unorm8;
    bench b(s, make_template(j, encoding == "binary", token));
    const tally t = b.run(progress_bar::stderr_is_terminal() && !cl.has("--json"));

    const double seconds = std::max(b.measured_seconds(), 1e-9);
    const double jobs_per_s = static_cast<double>(t.jobs) / seconds;
    std::uint64_t errors = 0;
    for (const auto& [code, n] : t.errors) errors += n;
    const double n_ok = std::max<double>(1.0, static_cast<double>(t.jobs));
    const histogram& h = t.corrected;
    const histogram& u = t.uncorrected;

    if (cl.has("--json")) {
        nlohmann::json errs = nlohmann::json::object();
        for (const auto& [code, n] : t.errors) errs[code] = n;
        auto latency = [](const histogram& x) {
            return nlohmann::json{
                {"min", ms(x.min())},          {"p50", ms(x.percentile(50))},    {"p90", ms(x.percentile(90))},
                {"p99", ms(x.percentile(99))}, {"p999", ms(x.percentile(99.9))}, {"max", ms(x.max())},
                {"mean", x.mean() / 1e6}};
        };
        nlohmann::json servers = nlohmann::json::array();
        for (const auto& a : s.servers) servers.push_back(a.to_string());
        const nlohmann::json report = {{"servers", servers},
                                       {"mode", s.open_loop ? "open" : "closed"},
                                       {"rate", s.rate},
                                       {"connections", s.connections},
                                       {"encoding", encoding},
                                       {"format", format},
                                       {"vertices", vertices},
                                       {"lights", lights},
                                       {"seconds", seconds},
                                       {"jobs", t.jobs},
                                       {"jobs_per_s", jobs_per_s},
                                       {"vertices_per_s", jobs_per_s * static_cast<double>(vertices)},
                                       {"vertex_lights_per_s", jobs_per_s * static_cast<double>(vertices * lights)},
                                       {"mb_per_s_out", static_cast<double>(t.bytes_out) / seconds / 1e6},
                                       {"mb_per_s_in", static_cast<double>(t.bytes_in) / seconds / 1e6},
                                       {"latency_ms", latency(h)},
                                       {"latency_uncorrected_ms", latency(u)},
                                       {"errors", errs},
                                       {"reconnects", t.reconnects},
                                       {"server_mean_queue_us", t.queue_us / n_ok},
                                       {"server_mean_compute_us", t.compute_us / n_ok},
                                       {"server_mean_batch", t.batch / n_ok},
                                       {"client_cpu_cores", b.cpu_cores()}};
        std::cout << report.dump(2) << "\n";
    } else {
        std::string servers;
        for (const auto& a : s.servers) servers += (servers.empty() ? "" : ",") + a.to_string();
        std::printf("fflight bench: %s, %s, %s, %zu vertices x %zu lights\n", servers.c_str(),
                    s.open_loop ? ("open loop at " + std::to_string(static_cast<long long>(s.rate)) + " jobs/s over " +
                                   std::to_string(s.connections) + " connections")
                                      .c_str()
                                : ("closed loop, concurrency " + std::to_string(s.connections)).c_str(),
                    encoding.c_str(), vertices, lights);
        std::printf("  %.1f s measured after %.1f s warm-up: %llu jobs, %llu errors, %llu reconnects\n", seconds,
                    s.warmup_s, static_cast<unsigned long long>(t.jobs), static_cast<unsigned long long>(errors),
                    static_cast<unsigned long long>(t.reconnects));
        for (const auto& [code, n] : t.errors)
            std::printf("    %s: %llu\n", code.c_str(), static_cast<unsigned long long>(n));
        std::printf("  throughput: %.0f jobs/s, %.2f M vertices/s, %.1f M vertex-lights/s\n", jobs_per_s,
                    jobs_per_s * static_cast<double>(vertices) / 1e6,
                    jobs_per_s * static_cast<double>(vertices * lights) / 1e6);
        std::printf("  wire: %.1f MB/s out, %.1f MB/s in\n", static_cast<double>(t.bytes_out) / seconds / 1e6,
                    static_cast<double>(t.bytes_in) / seconds / 1e6);
        std::printf("  latency ms%s: min %.3f  p50 %.3f  p90 %.3f  p99 %.3f  p99.9 %.3f  max %.3f\n",
                    s.open_loop ? " (from each job's due time)" : "", ms(h.min()), ms(h.percentile(50)),
                    ms(h.percentile(90)), ms(h.percentile(99)), ms(h.percentile(99.9)), ms(h.max()));
        if (s.open_loop) {
            std::printf(
                "  latency ms (uncorrected, from the actual send): min %.3f  p50 %.3f  p90 %.3f  "
                "p99 %.3f  "
                "p99.9 %.3f  max %.3f\n",
                ms(u.min()), ms(u.percentile(50)), ms(u.percentile(90)), ms(u.percentile(99)), ms(u.percentile(99.9)),
                ms(u.max()));
        }
        std::printf("  server: mean queue %.0f us, mean compute %.0f us, mean batch %.1f jobs\n", t.queue_us / n_ok,
                    t.compute_us / n_ok, t.batch / n_ok);
        std::printf("  client: %.2f cores of CPU\n", b.cpu_cores());
    }
    return errors == 0 && t.jobs > 0 ? 0 : 1;  // a run that measured no job proves nothing
}

}  // namespace fflight::client
