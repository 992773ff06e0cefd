// load_generator: the channels, the open loop's clock, the reconnections.
#include "load_generator.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <deque>
#include <iostream>
#include <unordered_map>

#include <openssl/ssl.h>
#include <boost/asio.hpp>

#include "bench_progress.hpp"
#include "reply_reader.hpp"

namespace fflight::client {

namespace {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using clock_type = std::chrono::steady_clock;
constexpr auto use_tuple = asio::as_tuple(asio::use_awaitable);

}  // namespace

std::uint64_t tally::error_count() const {
    std::uint64_t n = 0;
    for (const auto& [code, count] : errors) n += count;
    return n;
}

std::uint64_t class_tally::error_count() const {
    std::uint64_t n = 0;
    for (const auto& [code, count] : errors) n += count;
    return n;
}

class load_generator::impl {
  public:
    impl(load_settings s, std::vector<request_template> t, std::function<std::size_t(std::uint64_t)> class_of)
        : s_(std::move(s)), t_(std::move(t)), class_of_(std::move(class_of)) {
        result_.classes.resize(t_.size());
    }

    tally run(bool live) {
        live_ = live;
        start_ = clock_type::now();
        // Warm-up by a count: the measurement starts with job number warmup_requests (issue()).
        measure_from_ = start_ + (s_.warmup_requests ? clock_type::duration::zero() : to_duration(s_.warmup_s));
        stop_at_ = s_.requests || s_.warmup_requests ? clock_type::time_point::max()
                                                     : measure_from_ + to_duration(s_.duration_s);
        for (std::size_t c = 0; c < s_.connections; ++c) {
            auto conn = std::make_shared<channel>(io_, s_.servers[c % s_.servers.size()]);
            channels_.push_back(conn);
            asio::co_spawn(io_, run_channel(conn), asio::detached);
        }
        if (s_.open_loop) asio::co_spawn(io_, schedule(), asio::detached);
        if (s_.interval_s > 0 && !s_.warmup_requests) asio::co_spawn(io_, report_intervals(), asio::detached);
        asio::co_spawn(io_, report_progress(), asio::detached);
        if (s_.stop_on_signals) {
            signals_.add(SIGINT);
            signals_.add(SIGTERM);
            signals_.async_wait([this](const boost::system::error_code& ec, int) {
                if (ec) return;
                interrupt();
            });
        }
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
        // The last interval: the answers after the last full one (none when the run ended on its edge).
        if (intervals_on_ &&
            (result_.intervals.empty() || result_.jobs > interval_jobs_ || result_.error_count() > interval_errors_))
            close_interval(std::max(measured_end_, interval_start_));
        return result_;
    }

    double measured_seconds() const { return std::chrono::duration<double>(measured_end_ - measure_from_).count(); }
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
        std::shared_ptr<bench_stream> socket;  // the current connection, while connected
        asio::steady_timer wakeup;
        server_address address;
        std::deque<std::pair<std::uint64_t, clock_type::time_point>> queue;  // open loop: id, intended time
        std::unordered_map<std::uint64_t, pending> in_flight;
        // Jobs to send again, before any other: a draining server's (not computed there).
        std::deque<std::pair<std::uint64_t, clock_type::time_point>> resend;
        std::uint64_t draining = 0;    // the generation the server said it is draining on (0: none)
        bool alive = true;             // false once done or given up
        bool connected = false;        // `socket` is open
        std::uint64_t generation = 0;  // counts the connections opened
        std::uint64_t answered = 0;    // responses on the current connection
    };

    static constexpr auto first_backoff = std::chrono::milliseconds(10);
    static constexpr auto pacing_tick = std::chrono::microseconds(250);  // the open loop's clock
    static constexpr auto max_backoff = std::chrono::milliseconds(500);
    static constexpr auto progress_tick = std::chrono::milliseconds(250);  // the live line's redraws

    static clock_type::duration to_duration(double seconds) {
        return std::chrono::duration_cast<clock_type::duration>(std::chrono::duration<double>(seconds));
    }

    // Whether a job due at `now` is to be sent: --requests counts the jobs after the warm-up.
    bool issuing(clock_type::time_point now) const {
        if (stopping_ || result_.interrupted) return false;
        if (s_.requests) return measured_issued_ < s_.requests;
        return now < stop_at_;
    }

    // A new job's id, due at `intended`; the job numbered warmup_requests starts the measurement.
    std::uint64_t issue(clock_type::time_point intended) {
        const std::uint64_t id = next_id_++;
        if (s_.warmup_requests && id == s_.warmup_requests) {
            measure_from_ = intended;
            if (!s_.requests) stop_at_ = intended + to_duration(s_.duration_s);
            if (s_.interval_s > 0) asio::co_spawn(io_, report_intervals(), asio::detached);
        }
        if (measured(id, intended)) ++measured_issued_;
        ++issued_;
        return id;
    }

    bool warming(std::uint64_t id, clock_type::time_point intended) const {
        return id < s_.warmup_requests || intended < measure_from_;
    }
    bool measured(std::uint64_t id, clock_type::time_point intended) const {
        return !warming(id, intended) && intended < stop_at_;
    }

    // Job `id` failed as `why`: an error of the measurement, or of the warm-up.
    void fail(std::uint64_t id, clock_type::time_point intended, const std::string& why) {
        if (measured(id, intended)) {
            ++result_.errors[why];
            ++result_.classes[class_of(id)].errors[why];
            ++outcomes_;
        } else if (warming(id, intended)) {
            ++result_.warmup_errors[why];
        }
    }

    // Whether a channel has work that a new connection would carry.
    bool wants_connection(const channel& c) const {
        if (stopping_ || !c.alive) return false;
        if (!c.resend.empty()) return true;
        if (s_.open_loop) return !c.queue.empty() || !stop_issuing_;
        return issuing(clock_type::now());
    }

    void record(const reply_reader::reply& reply, std::uint64_t id, const pending& p, clock_type::time_point now) {
        const response& r = reply.r;
        if (!measured(id, p.intended)) {
            if (!warming(id, p.intended)) return;
            if (r.ok)
                ++result_.warmup_jobs;
            else {
                const std::string code(to_string(r.code));
                ++result_.warmup_errors[code];
                result_.error_messages.emplace(code, (r.field.empty() ? "" : r.field + ": ") + r.message);
            }
            return;
        }
        ++outcomes_;
        measured_end_ = std::max(measured_end_, now);
        result_.bytes_in += reply.bytes;
        class_tally& by_class = result_.classes[class_of(id)];
        if (r.ok) {
            ++result_.jobs;
            ++by_class.jobs;
            by_class.corrected.record(static_cast<std::uint64_t>((now - p.intended).count()));
            result_.corrected.record(static_cast<std::uint64_t>((now - p.intended).count()));
            if (s_.interval_s > 0) {
                interval_latency_.record(static_cast<std::uint64_t>((now - p.intended).count()));
                interval_uncorrected_.record(static_cast<std::uint64_t>((now - p.sent).count()));
            }
            result_.uncorrected.record(static_cast<std::uint64_t>((now - p.sent).count()));
            result_.queue_us += static_cast<double>(r.stats.queue_us);
            result_.compute_us += static_cast<double>(r.stats.compute_us);
            result_.batch += static_cast<double>(r.stats.batch_size);
        } else {
            const std::string code(to_string(r.code));
            ++result_.errors[code];
            ++by_class.errors[code];
            result_.error_messages.emplace(code, (r.field.empty() ? "" : r.field + ": ") + r.message);
        }
        check_done();
    }

    void check_done() {
        if (s_.requests && outcomes_ >= s_.requests) stop();
    }

    std::uint64_t error_count() const { return result_.error_count(); }

    std::size_t class_of(std::uint64_t id) const { return t_.size() == 1 ? 0 : class_of_(id); }

    // A signal: the measurement ends now; what was sent before is still awaited and counted.
    void interrupt() {
        boost::system::error_code ignored;
        signals_.clear(ignored);  // a second one kills, as without
        result_.interrupted = true;
        stop_at_ = std::min(stop_at_, clock_type::now());
        if (live_) std::fputs("\r\033[K", stderr);
        std::cerr << "fflight bench: interrupted: sending no more; the report covers what was measured\n";
        for (auto& c : channels_) c->wakeup.cancel();
    }

    void stop() {
        if (stopping_) return;
        stopping_ = true;
        boost::system::error_code ignored;
        signals_.cancel(ignored);
        for (auto& c : channels_) c->wakeup.cancel();
        progress_timer_.cancel();  // not a second's idle before the run returns
        interval_timer_.cancel();
    }

    // The connection `generation` of `c` has failed (or timed out): its jobs
    // in flight count as `why`, and the socket is closed. The channel lives
    // on; its writer decides whether to reconnect.
    void lose(channel& c, std::uint64_t generation, const std::string& why) {
        if (!c.connected || c.generation != generation) return;
        c.connected = false;
        for (const auto& [id, p] : c.in_flight) {
            if (c.draining == generation)  // the server said it would compute nothing more here
                send_again(c, id, p.intended);
            else
                fail(id, p.intended, why);
        }
        c.in_flight.clear();
        c.socket->close();
        c.socket.reset();
        c.wakeup.cancel();
        check_done();
    }

    // Job `id`, not computed by a draining server, goes out again first on the channel's next
    // connection.
    void send_again(channel& c, std::uint64_t id, clock_type::time_point intended) {
        c.resend.emplace_back(id, intended);
        if (measured(id, intended)) ++result_.resent;
    }

    // The channel is done: its jobs still queued (open loop) count as `why`.
    void retire(channel& c, const std::string& why) {
        if (!c.alive) return;
        lose(c, c.generation, why);
        c.alive = false;
        for (const auto& [id, intended] : c.queue) fail(id, intended, why);
        c.queue.clear();
        for (const auto& [id, intended] : c.resend) fail(id, intended, why);
        c.resend.clear();
        c.wakeup.cancel();
        check_done();
        if (std::all_of(channels_.begin(), channels_.end(), [](const auto& ch) { return !ch->alive; })) stop();
    }

    // The open loop's clock: job k is due at start + its arrival_schedule time. It ticks at
    // most every pacing_tick: a job due between two ticks goes out at the
    // next one, never early, its latency counted from its due time all the
    // same. (A timer per job at 10,000 jobs/s cost the client more than its
    // sends: each re-arms the reactor's timerfd, two system calls. wrk2's
    // clock ticks by the millisecond.)
    asio::awaitable<void> schedule() {
        asio::steady_timer timer(io_);
        arrival_schedule arrivals(s_.arrival, s_.rate, s_.seed);
        auto tick = clock_type::time_point::min();
        for (std::uint64_t k = 0;; ++k) {
            const auto due = start_ + to_duration(arrivals.next());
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
            to->queue.emplace_back(issue(due), due);
            to->wakeup.cancel();
        }
        stop_issuing_ = true;
        for (auto& c : channels_) c->wakeup.cancel();
    }

    // Opens a connection to the channel's address; the error's text when it cannot.
    asio::awaitable<std::string> connect(channel& c, std::shared_ptr<bench_stream>& socket) {
        tcp::resolver resolver(io_);
        auto [rec, endpoints] =
            co_await resolver.async_resolve(c.address.host, std::to_string(c.address.port), use_tuple);
        if (rec) co_return "resolve " + c.address.to_string() + ": " + rec.message();
        auto s = std::make_shared<tcp::socket>(io_);
        auto [cec, ep] = co_await asio::async_connect(*s, endpoints, use_tuple);
        if (cec) co_return "connect " + c.address.to_string() + ": " + cec.message();
        boost::system::error_code ec;
        s->set_option(tcp::no_delay(true), ec);
        if (!s_.tls) {
            socket = std::make_shared<bench_stream>(std::move(*s));
            co_return std::string();
        }
        // The handshake, timed apart from the jobs.
        auto tls = std::make_shared<bench_stream::tls_stream>(std::move(*s), static_cast<SSL_CTX*>(s_.tls->native()));
        s_.tls->prepare(tls->native_handle(), c.address.host);
        const auto started = clock_type::now();
        const auto hec = co_await tls->handshake(bench_stream::tls_stream::role::client);
        if (hec) co_return "TLS handshake with " + c.address.to_string() + ": " + hec.message();
        result_.handshakes.record(static_cast<std::uint64_t>((clock_type::now() - started).count()));
        socket = std::make_shared<bench_stream>(std::move(tls));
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
        bool recycled = false;  // the last connection was closed by --reconnect-every
        const auto give_up = [&](const std::string& error) {
            std::cerr << "fflight bench: gave up reconnecting to " << c->address.to_string() << " after "
                      << static_cast<double>(s_.timeout.count()) / 1000.0 << " s: " << error << "\n";
            retire(*c, "connection_error");
        };
        while (c->alive) {
            if (ever_connected && !wants_connection(*c)) break;
            std::shared_ptr<bench_stream> socket;
            const std::string error = co_await connect(*c, socket);
            if (!socket) {
                if (!ever_connected) {  // nothing there at the start: give up at once, counted
                    if (!reported_connect_error_) std::cerr << "fflight bench: " << error << "\n";
                    reported_connect_error_ = true;
                    ++result_.errors["connection_error"];
                    retire(*c, "connection_error");
                    co_return;
                }
                const auto now = clock_type::now();
                if (now - unproductive_since >= s_.timeout) co_return give_up(error);
                co_await nap(*c, now + backoff);
                backoff = std::min<clock_type::duration>(2 * backoff, max_backoff);
                continue;
            }
            if (ever_connected && !recycled) ++result_.reconnects;
            recycled = false;
            ever_connected = true;
            c->socket = socket;
            c->connected = true;
            c->answered = 0;
            const std::uint64_t generation = ++c->generation;
            asio::co_spawn(io_, read_responses(c, socket, generation), asio::detached);

            const sent how = co_await send_jobs(*c, *socket, generation);
            if (how == sent::all) break;
            if (how == sent::recycle) {  // --reconnect-every: every answer is in; a new connection
                lose(*c, generation, "connection_error");
                ++result_.planned_reconnects;
                recycled = true;
                continue;
            }
            if (how == sent::drained) {  // what is left unanswered goes out again on the next one
                lose(*c, generation, "connection_error");
                recycled = true;  // not a failure: no reconnect counted, no pause
                unproductive_since = clock_type::now();
                backoff = std::chrono::duration_cast<clock_type::duration>(first_backoff);
                continue;
            }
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

    // How send_jobs ended: nothing more to send, the connection failed,
    // --reconnect-every jobs were sent and answered on it,
    // or the server said it is draining on it and its answers are in (or it closed).
    enum class sent { all, failed, recycle, drained };

    // Sends the channel's jobs on connection `generation`.
    asio::awaitable<sent> send_jobs(channel& c, bench_stream& socket, std::uint64_t generation) {
        std::uint64_t sent_here = 0;
        std::string request;
        std::vector<asio::const_buffer> buffers;
        const auto up = [&] { return c.connected && c.generation == generation; };
        while (up()) {
            if (c.draining == generation) {  // nothing more here: its answers, then a new connection
                const auto deadline = clock_type::now() + s_.timeout;
                while (up() && !c.in_flight.empty() && clock_type::now() < deadline) co_await nap(c, deadline);
                co_return sent::drained;
            }
            if (s_.reconnect_every && sent_here >= s_.reconnect_every) {
                const auto deadline = clock_type::now() + s_.timeout;
                while (up() && !c.in_flight.empty() && clock_type::now() < deadline) co_await nap(c, deadline);
                if (up() && !c.in_flight.empty()) lose(c, generation, "timeout");
                co_return up() ? sent::recycle : sent::failed;
            }
            std::uint64_t id;
            clock_type::time_point intended;
            if (!c.resend.empty()) {
                std::tie(id, intended) = c.resend.front();
                c.resend.pop_front();
            } else if (s_.open_loop) {
                if (c.queue.empty()) {
                    if (stop_issuing_ || stopping_) co_return sent::all;
                    co_await nap(c, clock_type::time_point::max());
                    continue;
                }
                std::tie(id, intended) = c.queue.front();
                c.queue.pop_front();
                if (measured(id, intended)) {
                    const auto late = std::max(clock_type::now() - intended, clock_type::duration::zero());
                    result_.send_lateness.record(static_cast<std::uint64_t>(late.count()));
                    ++result_.sent;
                    if (late > tally::late_after) ++result_.sent_late;
                }
            } else {
                if (!c.in_flight.empty()) {  // closed loop: one job at a time
                    // At the end, the answer still due is awaited by the caller, up to --timeout.
                    if (!issuing(clock_type::now())) co_return sent::all;
                    co_await nap(c, stop_at_);
                    continue;
                }
                intended = clock_type::now();
                if (!issuing(intended)) co_return sent::all;
                id = issue(intended);
            }
            const request_template& t = t_[class_of(id)];
            t.stamp(request, id);
            buffers.clear();
            buffers.push_back(asio::buffer(request));
            for (const auto& s : t.sections) buffers.push_back(asio::buffer(s.data(), s.size()));
            c.in_flight[id] = {intended, clock_type::now()};
            ++sent_here;
            auto [ec, n] = co_await socket.write(buffers);
            if (ec) {
                lose(c, generation, "connection_error");
                co_return sent::failed;
            }
            if (measured(id, intended)) result_.bytes_out += n;
        }
        co_return sent::failed;
    }

    // Reads the answers of connection `generation` and matches them to the
    // jobs in flight.
    asio::awaitable<void> read_responses(std::shared_ptr<channel> c, std::shared_ptr<bench_stream> socket,
                                         std::uint64_t generation) {
        reply_reader reader(std::move(socket));
        reply_reader::reply reply;
        const auto up = [&] { return c->connected && c->generation == generation; };
        while (up()) {
            if (!co_await reader.next(reply)) break;
            if (!up()) break;
            const auto now = clock_type::now();
            ++c->answered;
            if (reply.readable && reply.r.notice == "draining" && c->draining != generation) {
                c->draining = generation;  // the server computes nothing more sent here
                ++result_.drained;
                c->wakeup.cancel();
            }
            if (!reply.readable) {  // not fflight's protocol: no use going on with this address
                ++result_.errors["unreadable_response"];
                if (!reported_unreadable_) {
                    reported_unreadable_ = true;
                    if (live_) std::fputs("\r\033[K", stderr);
                    std::cerr << "fflight bench: " << not_fflight(c->address.to_string(), reply.head) << "\n";
                }
                retire(*c, "unreadable_response");
                break;
            }
            if (reply.r.id == "null" && reply.r.notice == "draining") continue;  // the notice itself
            const auto it = c->in_flight.find(request_template::id_number(reply.r.id));
            if (it == c->in_flight.end()) {
                ++result_.errors["unmatched_response"];
                continue;
            }
            const std::uint64_t id = it->first;
            const pending p = it->second;
            c->in_flight.erase(it);
            if (!reply.r.ok && reply.r.notice == "draining") {  // not computed: elsewhere
                send_again(*c, id, p.intended);
                c->wakeup.cancel();
                continue;
            }
            record(reply, id, p, now);
            c->wakeup.cancel();
        }
        lose(*c, generation, "connection_error");
    }

    // The live line (bench_progress), redrawn every progress_tick while `live_`.
    asio::awaitable<void> report_progress() {
        asio::steady_timer& timer = progress_timer_;
        std::uint64_t last_jobs = 0;
        auto last = start_;
        const double total_s = s_.requests || s_.warmup_requests ? 0.0 : s_.warmup_s + s_.duration_s;
        for (std::uint64_t tick = 1; !stopping_; ++tick) {
            timer.expires_at(start_ + tick * progress_tick);
            co_await timer.async_wait(use_tuple);
            if (!live_ || stopping_) continue;
            const auto now = clock_type::now();
            bench_progress p;
            p.elapsed_s = std::chrono::duration<double>(now - start_).count();
            p.total_s = total_s;
            p.jobs = result_.jobs;
            p.requests = s_.requests;
            const double span = std::chrono::duration<double>(now - last).count();
            p.rate = span > 0 ? static_cast<double>(result_.jobs - last_jobs) / span : 0.0;
            p.p99_ms = static_cast<double>(result_.corrected.percentile(99)) / 1e6;
            p.errors = error_count();
            p.warming = now < measure_from_;
            std::fprintf(stderr, "\r\033[K%s", format_progress(p).c_str());
            std::fflush(stderr);
            last_jobs = result_.jobs;
            last = now;
        }
    }

    // The time series: an interval closes every interval_s after the measurement's start, and
    // once more at the end for the answers after the last.
    asio::awaitable<void> report_intervals() {
        intervals_on_ = true;
        interval_start_ = measure_from_;
        for (std::uint64_t i = 1; !stopping_; ++i) {
            interval_timer_.expires_at(measure_from_ + to_duration(static_cast<double>(i) * s_.interval_s));
            co_await interval_timer_.async_wait(use_tuple);
            if (stopping_) break;
            close_interval(clock_type::now());
        }
    }

    // The interval from interval_start_ to `end`: into the tally, and a line on stderr.
    void close_interval(clock_type::time_point end) {
        bench_interval i;
        i.start_s = std::chrono::duration<double>(interval_start_ - measure_from_).count();
        i.seconds = std::chrono::duration<double>(end - interval_start_).count();
        i.jobs = result_.jobs - interval_jobs_;
        i.errors = result_.error_count() - interval_errors_;
        i.jobs_per_s = i.seconds > 0 ? static_cast<double>(i.jobs) / i.seconds : 0.0;
        i.p50_ms = static_cast<double>(interval_latency_.percentile(50)) / 1e6;
        i.p99_ms = static_cast<double>(interval_latency_.percentile(99)) / 1e6;
        i.max_ms = static_cast<double>(interval_latency_.max()) / 1e6;
        result_.intervals.push_back(i);
        result_.interval_histograms.push_back(
            {packed_histogram::pack(interval_latency_), packed_histogram::pack(interval_uncorrected_)});
        interval_start_ = end;
        interval_jobs_ = result_.jobs;
        interval_errors_ = result_.error_count();
        interval_latency_ = histogram();
        interval_uncorrected_ = histogram();
        if (!s_.interval_lines) return;
        if (live_) std::fputs("\r\033[K", stderr);
        std::fprintf(stderr,
                     "fflight bench: %.2f s +%.2f s: %.0f jobs/s, %llu jobs ok, %llu failed, p50 %.3f ms, p99 %.3f ms, "
                     "max %.3f ms\n",
                     i.start_s, i.seconds, i.jobs_per_s, static_cast<unsigned long long>(i.jobs),
                     static_cast<unsigned long long>(i.errors), i.p50_ms, i.p99_ms, i.max_ms);
    }

    load_settings s_;
    std::vector<request_template> t_;  // by class
    std::function<std::size_t(std::uint64_t)> class_of_;
    asio::io_context io_{1};
    asio::steady_timer progress_timer_{io_};
    asio::steady_timer interval_timer_{io_};
    asio::signal_set signals_{io_};  // stop_on_signals
    bool intervals_on_ = false;
    clock_type::time_point interval_start_;
    std::uint64_t interval_jobs_ = 0, interval_errors_ = 0;  // the tally's counts when the interval began
    histogram interval_latency_, interval_uncorrected_;
    std::vector<std::shared_ptr<channel>> channels_;
    clock_type::time_point start_, measure_from_, stop_at_, measured_end_{};
    std::uint64_t next_id_ = 0, issued_ = 0;
    std::uint64_t measured_issued_ = 0, outcomes_ = 0;  // jobs of the measurement sent, and answered or failed
    bool stopping_ = false, stop_issuing_ = false, live_ = false, reported_connect_error_ = false,
         reported_reconnect_ = false, reported_unreadable_ = false;
    double cpu_seconds_ = 0, wall_seconds_ = 0;
    tally result_;
};

load_generator::load_generator(load_settings s, request_template t) {
    std::vector<request_template> one;
    one.push_back(std::move(t));
    impl_ = std::make_unique<impl>(std::move(s), std::move(one), [](std::uint64_t) { return std::size_t{0}; });
}
load_generator::load_generator(load_settings s, std::vector<request_template> templates,
                               std::function<std::size_t(std::uint64_t)> class_of)
    : impl_(std::make_unique<impl>(std::move(s), std::move(templates), std::move(class_of))) {}
load_generator::~load_generator() = default;
tally load_generator::run(bool live) { return impl_->run(live); }
double load_generator::measured_seconds() const { return impl_->measured_seconds(); }
double load_generator::cpu_cores() const { return impl_->cpu_cores(); }

}  // namespace fflight::client
