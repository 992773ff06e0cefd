// The TCP server: accepts connections (up to the limit), makes the TLS
// handshake when TLS is on (--tls-cert; certificates reloaded on SIGHUP),
// starts a session for each, serves metrics over HTTP when asked, and on
// SIGINT/SIGTERM drains:
// stop accepting, report not ready, let accepted jobs finish within the
// grace period, answer new ones with `unavailable`, exit 0.
#include "server.hpp"

#include <pthread.h>

#include <csignal>
#include <cstdio>
#include <mutex>
#include <thread>
#include <vector>

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/experimental/awaitable_operators.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/ssl/context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>

#include "log.hpp"
#include "metrics_http.hpp"
#include "retry_hint.hpp"
#include "session.hpp"
#include "tls_context.hpp"

namespace fflight::server {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
constexpr auto use_tuple = asio::as_tuple(asio::use_awaitable);

namespace {

tcp::endpoint resolve(asio::io_context& ioc, const endpoint& e) {
    boost::system::error_code ec;
    const auto address = asio::ip::make_address(e.host, ec);
    if (!ec) return {address, e.port};
    tcp::resolver resolver(ioc);
    const auto results = resolver.resolve(e.host, std::to_string(e.port), ec);
    if (ec || results.empty()) throw std::runtime_error("cannot resolve '" + e.host + "': " + ec.message());
    return *results.begin();
}

void open_acceptor(tcp::acceptor& acceptor, const tcp::endpoint& at, const std::string& what) {
    try {
        acceptor.open(at.protocol());
        acceptor.set_option(tcp::acceptor::reuse_address(true));
        acceptor.bind(at);
        acceptor.listen(asio::socket_base::max_listen_connections);
    } catch (const boost::system::system_error& e) {
        throw std::runtime_error("cannot listen on " + at.address().to_string() + ":" + std::to_string(at.port()) +
                                 " (" + what + "): " + e.code().message());
    }
}

std::string endpoint_text(const tcp::endpoint& e) {
    const std::string host = e.address().to_string();
    return (e.address().is_v6() ? "[" + host + "]" : host) + ":" + std::to_string(e.port());
}

class tcp_server {
  public:
    tcp_server(request_handler& handler, const config& c)
        : cfg_(c),
          ioc_(static_cast<int>(threads())),
          codec_pool_(c.codec_threads),
          receiving_(c.max_receive_bytes),
          ctx_{handler, c, metrics_, codec_pool_, receiving_},
          acceptor_(ioc_),
          metrics_acceptor_(ioc_),
          listening_(asio::make_strand(ioc_)),
          signals_(ioc_, SIGINT, SIGTERM),
          reload_signal_(ioc_) {
        if (c.tls()) tls_context_ = make_tls_context(c);
        attach_metrics(metrics_, handler, [this] {
            return std::vector<gauge_reading>{
                {"receiving_bytes",
                 "Bytes of requests being received or waiting for a device, all connections (--max-receive-bytes).",
                 static_cast<double>(ctx_.receiving.used())},
                {"requests_in_flight", "Requests read and not yet answered, all connections.",
                 static_cast<double>(in_flight())},
                {"tls_handshake_failures", "TLS handshakes refused or failed (no, bad or unlisted certificate...).",
                 static_cast<double>(ctx_.tls->handshake_failures.load())},
                {"tls_handshake_timeouts", "TLS handshakes not finished within --tls-handshake-timeout.",
                 static_cast<double>(ctx_.tls->handshake_timeouts.load())},
                {"tls_plaintext_refused", "Plaintext connections refused on the TLS port.",
                 static_cast<double>(ctx_.tls->plaintext_refused.load())},
                {"tls_on_plain_refused", "TLS handshakes refused on the plaintext port.",
                 static_cast<double>(ctx_.tls->tls_on_plain.load())},
                {"tls_reloads", "Certificates reloaded on SIGHUP.", static_cast<double>(ctx_.tls->reloads.load())}};
        });
    }

    int run() {
        listen_on_first_free(acceptor_, cfg_.listen);
        if (cfg_.metrics_listen) {
            open_acceptor(metrics_acceptor_, resolve(ioc_, *cfg_.metrics_listen), "--metrics-listen");
            asio::co_spawn(listening_, serve_metrics_http(metrics_acceptor_, ctx_), asio::detached);
            log_info("metrics on http://" + endpoint_text(metrics_acceptor_.local_endpoint()) + "/metrics");
        }
        asio::co_spawn(listening_, accept_loop(), asio::detached);
        signals_.async_wait([this](const boost::system::error_code& ec, int signal) {
            if (ec) return;
            log_info(std::string("received ") + (signal == SIGINT ? "SIGINT" : "SIGTERM") + ": draining");
            asio::co_spawn(listening_, drain(), asio::detached);
        });
        if (cfg_.tls()) {
            reload_signal_.add(SIGHUP);
            wait_for_reload();
        }

        // Scripts read the address from this line: nothing after it.
        const std::string listening = "listening on " + endpoint_text(acceptor_.local_endpoint());
        std::printf("%s\n", listening.c_str());
        std::fflush(stdout);
        log_info(listening);

        std::vector<std::thread> extra;
        for (std::size_t i = 1; i < threads(); ++i) {
            extra.emplace_back([this] {
                ::pthread_setname_np(::pthread_self(), "ffl-io");  // for top -H, perf and ps -L
                ioc_.run();
            });
        }
        ioc_.run();
        for (auto& t : extra) t.join();

        // Completions that still arrive (a job running past the grace period)
        // have nowhere to go.
        ctx_.gate->close();
        codec_pool_.join();
        log_info("stopped");
        return 0;
    }

  private:
    // HOST:PORT, or the first port of HOST:PORT-LAST that is free (replicas
    // sharing the host's network, each on its own port).
    void listen_on_first_free(tcp::acceptor& acceptor, const endpoint& e) {
        for (std::uint32_t port = e.port;; ++port) {
            endpoint one = e;
            one.port = static_cast<std::uint16_t>(port);
            try {
                open_acceptor(acceptor, resolve(ioc_, one), "--listen");
                return;
            } catch (const std::exception&) {
                boost::system::error_code ec;
                acceptor.close(ec);
                if (port >= e.last_port) throw;
            }
        }
    }

    // SIGHUP: a new context from the same files for new connections; open
    // ones keep the one they were made with. A context that fails to load
    // leaves the old one in use.
    void wait_for_reload() {
        reload_signal_.async_wait([this](const boost::system::error_code& ec, int) {
            if (ec) return;
            try {
                auto fresh = make_tls_context(cfg_);
                {
                    std::lock_guard lock(tls_mutex_);
                    tls_context_ = std::move(fresh);
                }
                ctx_.tls->reloads.fetch_add(1, std::memory_order_relaxed);
                log_info("SIGHUP: TLS certificates reloaded from " + cfg_.tls_cert + " and " + cfg_.tls_key);
            } catch (const std::exception& e) {
                log_warn(std::string("SIGHUP: keeping the TLS certificates in use: ") + e.what());
            }
            wait_for_reload();
        });
    }

    std::shared_ptr<asio::ssl::context> tls_context() {
        std::lock_guard lock(tls_mutex_);
        return tls_context_;
    }

    void start_session(connection_stream stream) {
        auto s = std::make_shared<session>(std::move(stream), ctx_);
        {
            std::lock_guard lock(sessions_mutex_);
            sessions_.push_back(s);
        }
        s->start();
    }

    // The TLS handshake, then the session, within --tls-handshake-timeout. A
    // plaintext client is answered a JSON line saying so (it reads it as an
    // error) rather than left to time out.
    asio::awaitable<void> tls_accept(tcp::socket socket, std::shared_ptr<asio::ssl::context> context) {
        struct pending {
            std::atomic<std::size_t>& count;
            ~pending() { --count; }
        } counted{handshaking_};
        boost::system::error_code ec;
        const auto remote = socket.remote_endpoint(ec);
        const std::string peer = ec ? "?" : endpoint_text(remote);
        auto tls = std::make_shared<connection_stream::tls_stream>(std::move(socket), context->native_handle());
        // handshaking, then expired when the timer closed the connection, or
        // refusing (a plaintext client: the timer ends the refusal).
        enum class phase { handshaking, expired, refusing };
        auto state = std::make_shared<phase>(phase::handshaking);
        asio::steady_timer timer(tls->get_executor(), cfg_.tls_handshake_timeout);
        timer.async_wait([tls, state, counters = ctx_.tls](const boost::system::error_code& e) {
            if (e) return;
            if (*state == phase::handshaking) {
                *state = phase::expired;
                counters->handshake_timeouts.fetch_add(1,
                                                       std::memory_order_relaxed);  // before the client sees the close
            }
            boost::system::error_code ignored;
            tls->next_layer().close(ignored);
        });
        auto& raw = tls->next_layer();
        auto [wait_ec] = co_await raw.async_wait(tcp::socket::wait_read, use_tuple);
        unsigned char first = 0;
        const std::size_t n = wait_ec ? 0 : raw.receive(asio::buffer(&first, 1), tcp::socket::message_peek, ec);
        const auto expired = [&] { return *state == phase::expired; };
        if (!expired() && !wait_ec && !ec && n == 1 && first != 0x16) {
            *state = phase::refusing;
            ctx_.tls->plaintext_refused.fetch_add(1, std::memory_order_relaxed);
            log_warn("refusing " + peer + ": plaintext on the TLS port (the client must use TLS: fflight --tls)");
            const std::string line = encode_json_response(request_handler::failure(
                "null", error(error_code::parse_error, "",
                              "this port speaks TLS: connect with TLS (fflight --tls, --tls-ca)")));
            co_await asio::async_write(raw, asio::buffer(line), use_tuple);
            // What the client sent is read and dropped until it closes (or the
            // timer does): closing over unread bytes would reset the
            // connection, and the client could lose the line.
            raw.shutdown(tcp::socket::shutdown_send, ec);
            char sink[4096];
            for (;;) {
                auto [read_ec, got] = co_await raw.async_read_some(asio::buffer(sink), use_tuple);
                if (read_ec) break;
            }
            timer.cancel();
            raw.close(ec);
            co_return;
        }
        if (!expired() && !wait_ec && !ec && n == 0) {  // connected and closed (a port probe): not a refusal
            log_debug("connection from " + peer + " closed before its TLS handshake");
            timer.cancel();
            raw.close(ec);
            co_return;
        }
        boost::system::error_code handshake_ec = wait_ec ? wait_ec : ec;
        if (!handshake_ec && n == 1) {
            handshake_ec = co_await tls->handshake(connection_stream::tls_stream::role::server);
        } else if (!handshake_ec) {
            handshake_ec = asio::error::eof;
        }
        timer.cancel();
        if (expired()) {
            log_warn("closing " + peer + ": the TLS handshake took longer than --tls-handshake-timeout");
            co_return;
        }
        if (handshake_ec) {
            ctx_.tls->handshake_failures.fetch_add(1, std::memory_order_relaxed);
            log_warn("TLS handshake with " + peer + " failed: " + handshake_ec.message());
            raw.close(ec);
            co_return;
        }
        if (ctx_.handler.state() == service_state::draining) {
            raw.close(ec);
            co_return;
        }
        start_session(connection_stream(std::move(tls)));
    }

    std::size_t threads() const {
        return cfg_.io_threads != 0 ? cfg_.io_threads : std::max(1u, std::thread::hardware_concurrency());
    }

    std::vector<std::shared_ptr<session>> live_sessions() {
        std::lock_guard lock(sessions_mutex_);
        std::vector<std::shared_ptr<session>> out;
        std::erase_if(sessions_, [](const std::weak_ptr<session>& w) { return w.expired(); });
        for (const auto& w : sessions_) {
            if (auto s = w.lock()) out.push_back(std::move(s));
        }
        return out;
    }

    std::size_t in_flight() {
        std::size_t n = 0;
        for (const auto& s : live_sessions()) n += s->in_flight();
        return n;
    }

    asio::awaitable<void> refuse(tcp::socket socket) {
        response busy = request_handler::failure(
            "null",
            error(error_code::busy, "",
                  "too many connections (the limit is " + std::to_string(cfg_.max_connections) + "): retry later"));
        busy.retry_after_ms = retry_after_ms(ctx_.handler.jobs().queue_seconds(), connection_retry_floor_ms);
        const std::string line = encode_json_response(busy);
        asio::steady_timer timer(socket.get_executor(), cfg_.refuse_timeout);
        using namespace asio::experimental::awaitable_operators;
        co_await (asio::async_write(socket, asio::buffer(line), use_tuple) || timer.async_wait(use_tuple));
        boost::system::error_code ec;
        socket.shutdown(tcp::socket::shutdown_both, ec);
        socket.close(ec);
    }

    asio::awaitable<void> accept_loop() {
        for (;;) {
            auto [ec, socket] = co_await acceptor_.async_accept(asio::make_strand(ioc_), use_tuple);
            if (ec) {
                if (!acceptor_.is_open() || ec == asio::error::operation_aborted) break;
                // Out of file descriptors and the like: pause rather than spin.
                log_warn("accept failed: " + ec.message());
                asio::steady_timer pause(ioc_, cfg_.accept_retry_delay);
                co_await pause.async_wait(use_tuple);
                continue;
            }
            boost::system::error_code opt;
            socket.set_option(tcp::no_delay(true), opt);
            if (live_sessions().size() + handshaking_.load() >= cfg_.max_connections) {
                metrics_.connection_refused();
                log_warn("refusing a connection: " + std::to_string(cfg_.max_connections) + " are open");
                asio::co_spawn(socket.get_executor(), refuse(std::move(socket)), asio::detached);
                continue;
            }
            if (cfg_.tls()) {
                ++handshaking_;
                asio::co_spawn(socket.get_executor(), tls_accept(std::move(socket), tls_context()), asio::detached);
                continue;
            }
            start_session(connection_stream(std::move(socket)));
        }
    }

    asio::awaitable<void> drain() {
        ctx_.handler.set_state(service_state::draining);
        boost::system::error_code ec;
        acceptor_.close(ec);
        for (const auto& s : live_sessions()) s->notice_draining();
        auto& d = ctx_.handler.jobs();
        const auto deadline = std::chrono::steady_clock::now() + cfg_.grace_period;
        asio::steady_timer timer(ioc_);
        for (;;) {
            const std::size_t pending = in_flight();
            if (pending == 0 && d.queued_jobs() == 0 && d.pending_vertices() == 0) {
                log_info("drained: every accepted request is answered");
                break;
            }
            if (std::chrono::steady_clock::now() >= deadline) {
                log_warn("grace period over with " + std::to_string(pending) + " request(s) unanswered");
                break;
            }
            timer.expires_after(cfg_.drain_poll);
            co_await timer.async_wait(use_tuple);
        }
        // Requests read since the count above, or waiting in a connection
        // (answered `unavailable`), are answered before their connection
        // closes: finish, not close; for --finish-timeout at most, none once
        // the grace period is over.
        const auto give_up = std::min(deadline, std::chrono::steady_clock::now() + cfg_.finish_timeout);
        for (const auto& s : live_sessions()) s->finish(give_up);
        metrics_acceptor_.close(ec);
        signals_.cancel(ec);
        reload_signal_.cancel(ec);
    }

    const config& cfg_;
    server::metrics metrics_;
    asio::io_context ioc_;
    asio::thread_pool codec_pool_;
    receive_budget receiving_;
    server_context ctx_;
    tcp::acceptor acceptor_;
    tcp::acceptor metrics_acceptor_;
    // The accept loops and drain() run on this strand: drain() closes the
    // acceptors while the loops wait on them, and an acceptor is not safe
    // for concurrent use (TSan saw close() race the loop's is_open() on the
    // io_context's threads).
    asio::strand<asio::io_context::executor_type> listening_;
    asio::signal_set signals_;
    asio::signal_set reload_signal_;  // SIGHUP, with TLS on
    std::mutex tls_mutex_;
    std::shared_ptr<asio::ssl::context> tls_context_;  // for new connections (tls_mutex_)
    std::atomic<std::size_t> handshaking_{0};          // TLS handshakes under way (count toward --max-connections)
    std::mutex sessions_mutex_;
    std::vector<std::weak_ptr<session>> sessions_;
};

}  // namespace

int run_tcp_server(request_handler& handler, const config& c) {
    tcp_server server(handler, c);
    return server.run();
}

}  // namespace fflight::server
