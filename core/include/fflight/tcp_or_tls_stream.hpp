// A connection's byte stream, TCP or TLS over it, for the server's sessions
// (server/connection_stream.hpp) and fflight bench's connections
// (client/bench_stream.hpp): reads and writes branch here, once per call,
// and every other use (the executor, shutdown, the peer's address) goes to
// the socket. The TLS handshake is done before (the stream is given a TLS
// stream whose handshake is done), so a user only ever reads and writes.
//
// Header-only (Boost.Asio's SSL stream over OpenSSL): fflight_core does not
// link either; the server and the client, which include it, do.
#pragma once

#include <cstddef>
#include <memory>
#include <tuple>
#include <vector>

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/awaitable.hpp>
#include <boost/asio/buffer.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/stream.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>

namespace fflight {

class tcp_or_tls_stream {
  public:
    using tcp = boost::asio::ip::tcp;
    using tls_stream = boost::asio::ssl::stream<tcp::socket>;
    using result = std::tuple<boost::system::error_code, std::size_t>;

    // Messages up to this size are gathered into one buffer before a TLS write.
    static constexpr std::size_t gather_limit = 64 * 1024;

    explicit tcp_or_tls_stream(tcp::socket socket) : socket_(std::move(socket)) {}
    // A TLS stream whose handshake is done.
    explicit tcp_or_tls_stream(std::shared_ptr<tls_stream> tls) : socket_(tls->get_executor()), tls_(std::move(tls)) {}

    tcp_or_tls_stream(tcp_or_tls_stream&&) = default;
    tcp_or_tls_stream& operator=(tcp_or_tls_stream&&) = delete;

    tcp::socket& socket() { return tls_ ? tls_->next_layer() : socket_; }
    const tcp::socket& socket() const { return tls_ ? tls_->next_layer() : socket_; }
    bool tls() const { return tls_ != nullptr; }

    boost::asio::awaitable<result> read_some(boost::asio::mutable_buffer b) {
        constexpr auto use_tuple = boost::asio::as_tuple(boost::asio::use_awaitable);
        return tls_ ? tls_->async_read_some(b, use_tuple) : socket_.async_read_some(b, use_tuple);
    }

    // All of `buffers`. Over TLS, each buffer of a sequence would be a TLS
    // record of its own, and a socket write (Asio's SSL stream writes one
    // buffer at a time): a small message's pieces (a binary frame's head and
    // sections, for one) are first copied into one buffer, so that they go
    // as one record in one write. One write at a time.
    template <class ConstBuffers>
    boost::asio::awaitable<result> write(const ConstBuffers& buffers) {
        constexpr auto use_tuple = boost::asio::as_tuple(boost::asio::use_awaitable);
        if (!tls_) return boost::asio::async_write(socket_, buffers, use_tuple);
        const std::size_t total = boost::asio::buffer_size(buffers);
        if (total <= gather_limit && pieces(buffers) > 1) {
            gathered_.resize(total);
            boost::asio::buffer_copy(boost::asio::buffer(gathered_), buffers);
            return boost::asio::async_write(*tls_, boost::asio::buffer(gathered_), use_tuple);
        }
        return boost::asio::async_write(*tls_, buffers, use_tuple);
    }

    void close() {
        boost::system::error_code ec;
        socket().close(ec);
    }

    // How many non-empty buffers `buffers` has.
    template <class ConstBuffers>
    static std::size_t pieces(const ConstBuffers& buffers) {
        std::size_t n = 0;
        for (auto it = boost::asio::buffer_sequence_begin(buffers); it != boost::asio::buffer_sequence_end(buffers);
             ++it) {
            if (boost::asio::const_buffer(*it).size() != 0) ++n;
        }
        return n;
    }

  private:
    tcp::socket socket_;  // plain TCP; unopened under TLS (the socket is tls_'s)
    std::shared_ptr<tls_stream> tls_;
    std::vector<char> gathered_;  // a small message's pieces, over TLS
};

}  // namespace fflight
