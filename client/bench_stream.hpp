// A bench connection's byte stream: TCP, or TLS over it (fflight bench
// --tls). The load generator reads and writes through it; the TLS handshake
// is made (and timed) when the connection is opened.
#pragma once

#include <cstddef>
#include <memory>
#include <tuple>

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/awaitable.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/stream.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>

namespace fflight::client {

class bench_stream {
  public:
    using tcp = boost::asio::ip::tcp;
    using tls_stream = boost::asio::ssl::stream<tcp::socket>;
    using result = std::tuple<boost::system::error_code, std::size_t>;

    explicit bench_stream(tcp::socket socket) : socket_(std::move(socket)) {}
    // A TLS stream whose handshake is done.
    explicit bench_stream(std::unique_ptr<tls_stream> tls) : socket_(tls->get_executor()), tls_(std::move(tls)) {}

    tcp::socket& socket() { return tls_ ? tls_->next_layer() : socket_; }

    boost::asio::awaitable<result> read_some(boost::asio::mutable_buffer b) {
        constexpr auto use_tuple = boost::asio::as_tuple(boost::asio::use_awaitable);
        return tls_ ? tls_->async_read_some(b, use_tuple) : socket_.async_read_some(b, use_tuple);
    }
    template <class ConstBuffers>
    boost::asio::awaitable<result> write(const ConstBuffers& buffers) {
        constexpr auto use_tuple = boost::asio::as_tuple(boost::asio::use_awaitable);
        return tls_ ? boost::asio::async_write(*tls_, buffers, use_tuple)
                    : boost::asio::async_write(socket_, buffers, use_tuple);
    }
    void close() {
        boost::system::error_code ec;
        socket().close(ec);
    }

  private:
    tcp::socket socket_;  // plain TCP; unopened under TLS (the socket is tls_'s)
    std::unique_ptr<tls_stream> tls_;
};

}  // namespace fflight::client
