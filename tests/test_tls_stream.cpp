// fflight/tcp_or_tls_stream.hpp in one process, a TLS pair over 127.0.0.1:
// what a write of several buffers puts on the wire, counted in TLS records
// read off the client's socket beneath its TLS.
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/ssl/context.hpp>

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
records write_over_tls(const std::vector<std::size_t>& pieces) {
    asio::io_context io;
    asio::ssl::context server_ctx(asio::ssl::context::tls_server);
    server_ctx.use_certificate_chain_file(cert("server.pem"));
    server_ctx.use_private_key_file(cert("server.key"), asio::ssl::context::pem);
    SSL_CTX_set_num_tickets(server_ctx.native_handle(), 0);  // nothing after the handshake but what is written
    SSL_CTX_set_min_proto_version(server_ctx.native_handle(), TLS1_3_VERSION);
    asio::ssl::context client_ctx(asio::ssl::context::tls_client);
    client_ctx.set_verify_mode(asio::ssl::verify_none);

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
            auto tls = std::make_shared<tcp_or_tls_stream::tls_stream>(std::move(s), server_ctx);
            co_await tls->async_handshake(asio::ssl::stream_base::server, asio::use_awaitable);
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
