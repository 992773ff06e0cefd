// fflight/tcp_or_tls_stream.hpp in one process, a TLS pair over 127.0.0.1,
// the other end Asio's ssl::stream (an independent user of OpenSSL): what a
// write of several buffers puts on the wire, counted in TLS records read off
// the client's socket beneath its TLS; and what a read gets: every byte of a
// big message, then the end of the stream, clean or cut short.
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/ssl/context.hpp>
#include <boost/asio/ssl/stream.hpp>
#include <boost/asio/write.hpp>

#include <iostream>
#include <string>
#include <vector>

#include <openssl/ssl.h>

#include "fflight/tcp_or_tls_stream.hpp"
#include "test_support.hpp"
#include "tls_test_support.hpp"

using namespace fflight;
using namespace fflight::test;
namespace asio = boost::asio;
using tcp = asio::ip::tcp;

namespace {

constexpr auto use_tuple = asio::as_tuple(asio::use_awaitable);

// The TLS records in `wire` (whole ones), and their payload bytes.
struct records {
    std::size_t count = 0, bytes = 0;
};
records count_records(const std::string& wire) {
    records r;
    std::size_t pos = 0;
    while (pos + 5 <= wire.size()) {
        const std::size_t len =
            (static_cast<unsigned char>(wire[pos + 3]) << 8) | static_cast<unsigned char>(wire[pos + 4]);
        if (pos + 5 + len > wire.size()) break;
        ++r.count;
        r.bytes += len;
        pos += 5 + len;
    }
    return r;
}

// Writes `pieces` (sizes) through a TLS tcp_or_tls_stream, the server's end;
// returns the records that reached the client's end, read raw.
struct contexts {
    asio::ssl::context server{asio::ssl::context::tls_server};
    asio::ssl::context client{asio::ssl::context::tls_client};
    contexts() {
        server.use_certificate_chain_file(cert("server.pem"));
        server.use_private_key_file(cert("server.key"), asio::ssl::context::pem);
        SSL_CTX_set_num_tickets(server.native_handle(), 0);  // nothing after the handshake but what is written
        SSL_CTX_set_min_proto_version(server.native_handle(), TLS1_3_VERSION);
        client.set_verify_mode(asio::ssl::verify_none);
    }
};

records write_over_tls(const std::vector<std::size_t>& pieces) {
    asio::io_context io;
    contexts ctx;
    auto& server_ctx = ctx.server;
    auto& client_ctx = ctx.client;

    tcp::acceptor acceptor(io, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
    const auto at = acceptor.local_endpoint();
    std::size_t total = 0;
    for (std::size_t p : pieces) total += p;
    std::vector<std::string> data;
    for (std::size_t k = 0; k < pieces.size(); ++k) data.emplace_back(pieces[k], static_cast<char>('a' + k));

    std::string wire;
    bool written = false;
    asio::co_spawn(
        io,
        [&]() -> asio::awaitable<void> {
            tcp::socket s = co_await acceptor.async_accept(asio::use_awaitable);
            auto tls = std::make_shared<tcp_or_tls_stream::tls_stream>(std::move(s), server_ctx.native_handle());
            if (co_await tls->handshake(tls_socket::role::server)) co_return;
            tcp_or_tls_stream stream(std::move(tls));
            std::vector<asio::const_buffer> buffers;
            for (const auto& d : data) buffers.push_back(asio::buffer(d));
            auto [ec, n] = co_await stream.write(buffers);
            written = !ec && n == total;
            stream.close();
        },
        asio::detached);
    asio::co_spawn(
        io,
        [&]() -> asio::awaitable<void> {
            asio::ssl::stream<tcp::socket> c(io, client_ctx);
            co_await c.next_layer().async_connect(at, asio::use_awaitable);
            co_await c.async_handshake(asio::ssl::stream_base::client, asio::use_awaitable);
            char buf[65536];
            for (;;) {  // beneath TLS: the records as they came
                auto [ec, n] = co_await c.next_layer().async_read_some(asio::buffer(buf), use_tuple);
                if (ec) break;
                wire.append(buf, n);
            }
        },
        asio::detached);
    io.run();
    REQUIRE(written);
    return count_records(wire);
}

}  // namespace

TEST_CASE("TLS stream: a small message's pieces go as one record; a big one's in full records", "[tls]") {
    // A binary frame's head and its sections, as fflightd answers small jobs.
    const records small = write_over_tls({40, 8 * 1024, 4 * 1024});  // under one record's 16 KiB
    INFO("small: " << small.count << " records, " << small.bytes << " bytes");
    CHECK(small.count == 1);
    // 2 MB in three pieces: TLS's 16 KiB records, the head's record besides.
    const std::vector<std::size_t> big_pieces = {40, 1 << 20, 1 << 20};
    const records big = write_over_tls(big_pieces);
    const std::size_t full = (big_pieces[1] + big_pieces[2]) / 16384;
    INFO("big: " << big.count << " records");
    CHECK(big.count >= full);
    CHECK(big.count <= full + 3);
}

namespace {

// What the server's end of a TLS tcp_or_tls_stream reads of `message`, sent
// by Asio's ssl::stream, and the error that ends the stream: the client
// closes with close_notify (`clean`) or drops the TCP connection without it.
struct read_result {
    std::string got;
    boost::system::error_code end;
    std::size_t reads = 0;
};
read_result read_over_tls(const std::string& message, bool clean) {
    asio::io_context io;
    contexts ctx;
    tcp::acceptor acceptor(io, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
    const auto at = acceptor.local_endpoint();
    read_result r;
    asio::co_spawn(
        io,
        [&]() -> asio::awaitable<void> {
            tcp::socket s = co_await acceptor.async_accept(asio::use_awaitable);
            auto tls = std::make_shared<tls_socket>(std::move(s), ctx.server.native_handle());
            if ((r.end = co_await tls->handshake(tls_socket::role::server))) co_return;
            tcp_or_tls_stream stream(std::move(tls));
            std::vector<char> buf(1 << 20);
            for (;;) {
                auto [ec, n] = co_await stream.read_some(asio::buffer(buf));
                if (ec) {
                    r.end = ec;
                    break;
                }
                ++r.reads;
                r.got.append(buf.data(), n);
            }
        },
        asio::detached);
    asio::co_spawn(
        io,
        [&]() -> asio::awaitable<void> {
            asio::ssl::stream<tcp::socket> c(io, ctx.client);
            co_await c.next_layer().async_connect(at, asio::use_awaitable);
            co_await c.async_handshake(asio::ssl::stream_base::client, asio::use_awaitable);
            co_await asio::async_write(c, asio::buffer(message), asio::use_awaitable);
            if (clean) {
                co_await c.async_shutdown(use_tuple);  // close_notify; the server does not answer it
            }
            c.next_layer().close();
        },
        asio::detached);
    io.run();
    return r;
}

}  // namespace

TEST_CASE("TLS stream: a big message read whole, then the end of the stream, clean or cut short", "[tls]") {
    std::string message(3 * 1024 * 1024 + 17, '\0');
    for (std::size_t k = 0; k < message.size(); ++k) message[k] = static_cast<char>((k * 7919) >> 5);
    const read_result clean = read_over_tls(message, true);
    CHECK(clean.got == message);
    CHECK(clean.end == asio::error::eof);
    // How many reads the 193 records took (OpenSSL reads ahead; how much is there depends on timing).
    std::cout << "TLS stream: 3 MiB in " << clean.reads << " reads\n";
    const read_result cut = read_over_tls(message, false);
    CHECK(cut.got == message);
    INFO("cut short: " << cut.end.message());
    CHECK(cut.end == asio::ssl::error::stream_truncated);
}

TEST_CASE("TLS stream: writing to a peer that has gone is an error, not SIGPIPE", "[tls]") {
    // OpenSSL's own socket BIO writes with write(2): the process would die of SIGPIPE here.
    asio::io_context io;
    contexts ctx;
    tcp::acceptor acceptor(io, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
    const auto at = acceptor.local_endpoint();
    boost::system::error_code handshake_ec, write_ec;
    bool wrote = false;
    asio::co_spawn(
        io,
        [&]() -> asio::awaitable<void> {  // the server: the handshake, then gone
            asio::ssl::stream<tcp::socket> s(co_await acceptor.async_accept(asio::use_awaitable), ctx.server);
            co_await s.async_handshake(asio::ssl::stream_base::server, asio::use_awaitable);
            s.next_layer().close();
        },
        asio::detached);
    asio::co_spawn(
        io,
        [&]() -> asio::awaitable<void> {  // the client, this file's tls_socket, writing on
            tcp::socket s(io);
            co_await s.async_connect(at, asio::use_awaitable);
            auto tls = std::make_shared<tls_socket>(std::move(s), ctx.client.native_handle());
            if ((handshake_ec = co_await tls->handshake(tls_socket::role::client))) co_return;
            tcp_or_tls_stream stream(std::move(tls));
            const std::string chunk(1 << 20, 'x');
            // On after the first error too: the reset comes first (ECONNRESET), the
            // broken pipe (EPIPE, the signal) on the writes after it.
            for (int k = 0, errors = 0; k < 64 && errors < 4; ++k) {
                auto [ec, n] = co_await stream.write(asio::buffer(chunk));
                wrote = true;
                if (ec && errors++ == 0) write_ec = ec;
            }
        },
        asio::detached);
    io.run();
    INFO("handshake: " << handshake_ec.message() << "; write: " << write_ec.message());
    REQUIRE_FALSE(handshake_ec);
    CHECK(wrote);
    CHECK((write_ec == boost::system::errc::broken_pipe || write_ec == boost::system::errc::connection_reset));
}
