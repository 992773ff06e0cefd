// A connection's byte stream: the TCP socket, or TLS over it (--tls-cert).
// One session serves either: reads and writes branch here, once per call,
// and every other use (the executor, shutdown, the peer's address) goes to
// the socket. The TLS handshake is done before the session starts
// (tls_handshake), so a session only ever reads and writes.
#pragma once

#include <cstddef>
#include <memory>
#include <system_error>
#include <tuple>

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/awaitable.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/stream.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>

namespace fflight::server {

class connection_stream {
  public:
    using tcp = boost::asio::ip::tcp;
    using tls_stream = boost::asio::ssl::stream<tcp::socket>;
    using result = std::tuple<boost::system::error_code, std::size_t>;

    explicit connection_stream(tcp::socket socket) : socket_(std::move(socket)) {}
    // A TLS stream whose handshake is done.
    explicit connection_stream(std::shared_ptr<tls_stream> tls) : socket_(tls->get_executor()), tls_(std::move(tls)) {}

    connection_stream(connection_stream&&) = default;
    connection_stream& operator=(connection_stream&&) = delete;

    tcp::socket& socket() { return tls_ ? tls_->next_layer() : socket_; }
    const tcp::socket& socket() const { return tls_ ? tls_->next_layer() : socket_; }
    bool tls() const { return tls_ != nullptr; }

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

  private:
    tcp::socket socket_;  // plain TCP; unopened under TLS (the socket is tls_'s)
    std::shared_ptr<tls_stream> tls_;
};

}  // namespace fflight::server
