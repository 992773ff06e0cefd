// The optional HTTP endpoint (Boost.Beast): /metrics in Prometheus' text
// format, /healthz (live) and /readyz (ready) for probes.
#pragma once

#include <boost/asio/awaitable.hpp>
#include <boost/asio/ip/tcp.hpp>

#include "server_context.hpp"

namespace fflight::server {

// Serves connections accepted on `acceptor` until it is closed.
boost::asio::awaitable<void> serve_metrics_http(boost::asio::ip::tcp::acceptor& acceptor, server_context& ctx);

}  // namespace fflight::server
