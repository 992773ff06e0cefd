// The TCP server: accepts connections (up to the limit), starts a session for
// each, serves metrics over HTTP when asked, and on SIGINT/SIGTERM drains:
// stop accepting, report not ready, let accepted jobs finish within the
// grace period, answer new ones with `unavailable`, exit 0.
#include "server.hpp"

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
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>

#include "log.hpp"
#include "metrics_http.hpp"
#include "session.hpp"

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
          signals_(ioc_, SIGINT, SIGTERM) {
        attach_metrics(metrics_, handler, [this] {
            return std::vector<gauge_reading>{
                {"receiving_bytes",
                 "Bytes of requests being received or waiting for a device, all connections (--max-receive-bytes).",
                 static_cast<double>(ctx_.receiving.used())},
                {"requests_in_flight", "Requests read and not yet answered, all connections.",
                 static_cast<double>(in_flight())}};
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

        const std::string listening = "listening on " + endpoint_text(acceptor_.local_endpoint());
        std::printf("%s\n", listening.c_str());
        std::fflush(stdout);
        log_info(listening);

        std::vector<std::thread> extra;
        for (std::size_t i = 1; i < threads(); ++i) extra.emplace_back([this] { ioc_.run(); });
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
        const std::string line = encode_json_response(request_handler::failure(
            "null",
            error(error_code::busy, "",
                  "too many connections (the limit is " + std::to_string(cfg_.max_connections) + "): retry later")));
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
            if (live_sessions().size() >= cfg_.max_connections) {
                metrics_.connection_refused();
                log_warn("refusing a connection: " + std::to_string(cfg_.max_connections) + " are open");
                asio::co_spawn(socket.get_executor(), refuse(std::move(socket)), asio::detached);
                continue;
            }
            auto s = std::make_shared<session>(std::move(socket), ctx_);
            {
                std::lock_guard lock(sessions_mutex_);
                sessions_.push_back(s);
            }
            s->start();
        }
    }

    asio::awaitable<void> drain() {
        ctx_.handler.set_state(service_state::draining);
        boost::system::error_code ec;
        acceptor_.close(ec);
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
    std::mutex sessions_mutex_;
    std::vector<std::weak_ptr<session>> sessions_;
};

}  // namespace

int run_tcp_server(request_handler& handler, const config& c) {
    tcp_server server(handler, c);
    return server.run();
}

}  // namespace fflight::server
