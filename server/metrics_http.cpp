// The HTTP endpoint: one coroutine per connection, a router for /metrics,
// /healthz and /readyz, and the limits of --metrics-timeout and
// --metrics-max-request-bytes.
#include "metrics_http.hpp"

#include <algorithm>
#include <cstdint>

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "log.hpp"

namespace fflight::server {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;
constexpr auto use_tuple = asio::as_tuple(asio::use_awaitable);

namespace {

http::response<http::string_body> route(const http::request<http::string_body>& req, server_context& ctx) {
    http::response<http::string_body> res;
    res.version(req.version());
    res.set(http::field::server, "fflightd");
    const std::string_view target(req.target().data(), req.target().size());
    const std::string_view path = target.substr(0, target.find('?'));
    if (req.method() != http::verb::get && req.method() != http::verb::head) {
        res.result(http::status::method_not_allowed);
        res.set(http::field::allow, "GET, HEAD");
        res.body() = "only GET\n";
    } else if (path == "/metrics") {
        res.result(http::status::ok);
        res.set(http::field::content_type, "text/plain; version=0.0.4; charset=utf-8");
        res.body() = ctx.metrics.prometheus_text();
    } else if (path == "/healthz") {
        res.result(http::status::ok);
        res.body() = "live\n";
    } else if (path == "/readyz") {
        const health_status h = ctx.handler.health();
        res.result(h.ready ? http::status::ok : http::status::service_unavailable);
        res.body() = h.state + "\n";
    } else {
        res.result(http::status::not_found);
        res.body() = "not found: /metrics, /healthz, /readyz\n";
    }
    // Prometheus reads the text format's version from the Content-Type: only
    // the answers that set none get the plain one.
    if (res.find(http::field::content_type) == res.end())
        res.set(http::field::content_type, "text/plain; charset=utf-8");
    res.keep_alive(req.keep_alive());
    res.prepare_payload();
    if (req.method() == http::verb::head) res.body().clear();
    return res;
}

asio::awaitable<void> http_session(tcp::socket socket, server_context& ctx) {
    beast::tcp_stream stream(std::move(socket));
    const std::size_t max_request_bytes = ctx.cfg.metrics_max_request_bytes;
    beast::flat_buffer buffer(max_request_bytes);
    for (;;) {
        stream.expires_after(ctx.cfg.metrics_timeout);
        http::request_parser<http::string_body> parser;
        parser.body_limit(max_request_bytes);
        parser.header_limit(static_cast<std::uint32_t>(std::min<std::size_t>(max_request_bytes, UINT32_MAX)));
        auto [ec, n] = co_await http::async_read(stream, buffer, parser, use_tuple);
        if (ec) break;
        auto res = route(parser.get(), ctx);
        const bool keep_alive = res.keep_alive();
        auto [wec, wn] = co_await http::async_write(stream, res, use_tuple);
        if (wec || !keep_alive) break;
    }
    beast::error_code ec;
    stream.socket().shutdown(tcp::socket::shutdown_send, ec);
}

}  // namespace

asio::awaitable<void> serve_metrics_http(tcp::acceptor& acceptor, server_context& ctx) {
    for (;;) {
        auto [ec, socket] = co_await acceptor.async_accept(use_tuple);
        if (ec) {
            if (!acceptor.is_open()) break;
            continue;
        }
        asio::co_spawn(acceptor.get_executor(), http_session(std::move(socket), ctx), asio::detached);
    }
}

}  // namespace fflight::server
