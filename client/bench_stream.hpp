// A bench connection's byte stream: TCP, or TLS over it (fflight bench
// --tls): the server's sessions' stream (fflight/tcp_or_tls_stream.hpp).
// The load generator reads and writes through it; the TLS handshake is made
// (and timed) when the connection is opened.
#pragma once

#include "fflight/tcp_or_tls_stream.hpp"

namespace fflight::client {

using bench_stream = fflight::tcp_or_tls_stream;

}  // namespace fflight::client
