// fflightd's TCP transport: the listener, its sessions, metrics over HTTP,
// and graceful shutdown on SIGINT/SIGTERM.
#pragma once

#include "config.hpp"
#include "fflight/request_handler.hpp"

namespace fflight::server {

// Serves until a signal drains the server; returns the exit status (0).
int run_tcp_server(request_handler& handler, const config& c);

}  // namespace fflight::server
