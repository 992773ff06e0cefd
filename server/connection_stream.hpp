// A connection's byte stream: the TCP socket, or TLS over it (--tls-cert).
// One session serves either (fflight/tcp_or_tls_stream.hpp, which fflight
// bench's connections use too). The TLS handshake is done before the
// session starts (server.cpp's tls_accept), so a session only ever reads
// and writes.
#pragma once

#include "fflight/tcp_or_tls_stream.hpp"

namespace fflight::server {

using connection_stream = fflight::tcp_or_tls_stream;

}  // namespace fflight::server
