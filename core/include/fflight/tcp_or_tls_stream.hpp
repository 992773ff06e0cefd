// A connection's byte stream, TCP or TLS over it, for the server's sessions
// (server/connection_stream.hpp) and fflight bench's connections
// (client/bench_stream.hpp): reads and writes branch here, once per call,
// and every other use (the executor, shutdown, the peer's address) goes to
// the socket. The TLS handshake is done before (the stream is given a TLS
// socket whose handshake is done), so a user only ever reads and writes.
//
// TLS is OpenSSL on the socket's own descriptor (tls_socket, below), not
// Asio's ssl::stream: that one moves every 16 KiB record through memory
// BIOs and a buffer of its own, one socket operation and one completion a
// record each way, which cost TLS half of plaintext's throughput.
//
// Header-only: fflight_core links neither Boost's SSL nor OpenSSL; the
// server and the client, which include it, do.
#pragma once

#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/awaitable.hpp>
#include <boost/asio/buffer.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/error.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>

#include <openssl/err.h>
#include <openssl/ssl.h>

#include "fflight/tls_socket_bio.hpp"

namespace fflight {

// TLS over a TCP socket, OpenSSL reading and writing the descriptor itself
// (attach_socket, fflight/tls_socket_bio.hpp): it reads ahead, many records
// a read (read_buffer_bytes), and writes each record straight to the
// socket. When OpenSSL needs the socket
// readable or writable, the coroutine waits with the socket's async_wait.
// As Asio's ssl::stream: at most one read and one write at a time, on one
// strand, and the socket closed only on that strand (a call after the close
// fails instead of touching a descriptor number that may be reused).
class tls_socket {
  public:
    using tcp = boost::asio::ip::tcp;
    using result = std::tuple<boost::system::error_code, std::size_t>;
    enum class role { client, server };

    // OpenSSL's read-ahead buffer: 8 records of 16 KiB a socket read.
    static constexpr std::size_t read_buffer_bytes = 128 * 1024;

    // Throws std::runtime_error with OpenSSL's reason when it cannot make the SSL object.
    tls_socket(tcp::socket socket, SSL_CTX* context) : socket_(std::move(socket)), ssl_(SSL_new(context)) {
        if (!ssl_) throw std::runtime_error("TLS: cannot make a connection: " + error_text(ERR_get_error()));
        SSL_set_mode(ssl_, SSL_MODE_ENABLE_PARTIAL_WRITE | SSL_MODE_ACCEPT_MOVING_WRITE_BUFFER);
        SSL_set_read_ahead(ssl_, 1);
        SSL_set_default_read_buffer_len(ssl_, read_buffer_bytes);
    }
    tls_socket(const tls_socket&) = delete;
    tls_socket& operator=(const tls_socket&) = delete;
    ~tls_socket() { SSL_free(ssl_); }

    tcp::socket& next_layer() { return socket_; }
    const tcp::socket& next_layer() const { return socket_; }
    SSL* native_handle() { return ssl_; }
    tcp::socket::executor_type get_executor() { return socket_.get_executor(); }

    // The handshake, as `r`. Errors in Asio's SSL category (the reason as OpenSSL words it).
    boost::asio::awaitable<boost::system::error_code> handshake(role r) {
        boost::system::error_code ec;
        socket_.non_blocking(true, ec);  // OpenSSL's reads and writes must not block the thread
        if (ec) co_return ec;
        if (!attach_socket(ssl_, socket_.native_handle())) co_return failure(SSL_ERROR_SSL, 0);
        co_return co_await drive(
            [this, r](std::size_t&) { return r == role::server ? SSL_accept(ssl_) : SSL_connect(ssl_); });
    }

    // Some bytes into `b`: at least one, or an error (boost::asio::error::eof at a clean end).
    // SSL_read gives one record's bytes a call; the records already read ahead follow them
    // into `b`, so that a big buffer is filled by one call, as a socket read would fill it.
    boost::asio::awaitable<result> read_some(boost::asio::mutable_buffer b) {
        std::size_t got = 0;
        const auto ec = co_await drive([&](std::size_t& n) { return SSL_read_ex(ssl_, b.data(), b.size(), &n); }, &got);
        if (ec) co_return result{ec, 0};
        char* p = static_cast<char*>(b.data());
        while (got < b.size() && SSL_has_pending(ssl_) == 1) {
            ERR_clear_error();
            std::size_t n = 0;
            // A failure here (a record not all read ahead yet, the end, an error) is the next call's.
            if (SSL_read_ex(ssl_, p + got, b.size() - got, &n) != 1) break;
            got += n;
        }
        ERR_clear_error();
        co_return result{boost::system::error_code(), got};
    }

    // All of `b`, in records of up to 16 KiB.
    boost::asio::awaitable<result> write_all(boost::asio::const_buffer b) {
        const char* p = static_cast<const char*>(b.data());
        std::size_t done = 0;
        while (done < b.size()) {
            std::size_t n = 0;
            const auto ec =
                co_await drive([&](std::size_t& w) { return SSL_write_ex(ssl_, p + done, b.size() - done, &w); }, &n);
            if (ec) co_return result{ec, done};
            done += n;
        }
        co_return result{boost::system::error_code(), done};
    }

    static std::string error_text(unsigned long e) {
        char text[256];
        ERR_error_string_n(e, text, sizeof text);
        return text;
    }

  private:
    // Calls `call` (an SSL_* function's call: 1 on success, `n` its byte
    // count) until it succeeds or fails, waiting for the socket whenever
    // OpenSSL wants it readable or writable. OpenSSL's error queue is the
    // thread's: it is read before the coroutine can move to another thread.
    template <class Call>
    boost::asio::awaitable<boost::system::error_code> drive(Call call, std::size_t* n = nullptr) {
        constexpr auto use_tuple = boost::asio::as_tuple(boost::asio::use_awaitable);
        for (;;) {
            if (!socket_.is_open()) co_return boost::asio::error::bad_descriptor;
            ERR_clear_error();
            std::size_t count = 0;
            errno = 0;
            const int ret = call(count);
            if (ret == 1) {
                if (n) *n = count;
                co_return boost::system::error_code();
            }
            const int saved_errno = errno;  // the socket's, before anything else can set it
            const int err = SSL_get_error(ssl_, ret);
            if (err != SSL_ERROR_WANT_READ && err != SSL_ERROR_WANT_WRITE) co_return failure(err, saved_errno);
            auto [ec] = co_await socket_.async_wait(
                err == SSL_ERROR_WANT_READ ? tcp::socket::wait_read : tcp::socket::wait_write, use_tuple);
            if (ec) co_return ec;
        }
    }

    // What SSL_get_error's `err` means, as Asio's ssl::stream says it: the
    // end of the stream, the socket's errno, or OpenSSL's reason.
    static boost::system::error_code failure(int err, int saved_errno) {
        if (err == SSL_ERROR_ZERO_RETURN) return boost::asio::error::eof;
        const unsigned long e = ERR_get_error();
        ERR_clear_error();
        if (e == 0) {
            if (err == SSL_ERROR_SYSCALL && saved_errno != 0) return {saved_errno, boost::system::system_category()};
            return boost::asio::ssl::error::stream_truncated;  // the peer went without close_notify
        }
        if (ERR_GET_LIB(e) == ERR_LIB_SSL && ERR_GET_REASON(e) == SSL_R_UNEXPECTED_EOF_WHILE_READING)
            return boost::asio::ssl::error::stream_truncated;
        return {static_cast<int>(e), boost::asio::error::get_ssl_category()};
    }

    tcp::socket socket_;
    SSL* ssl_;
};

class tcp_or_tls_stream {
  public:
    using tcp = boost::asio::ip::tcp;
    using tls_stream = tls_socket;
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
        return tls_ ? tls_->read_some(b) : socket_.async_read_some(b, use_tuple);
    }

    // All of `buffers`. Over TLS, each buffer of a sequence would be a TLS
    // record of its own, and a socket write: a small message's pieces (a
    // binary frame's head and sections, for one) are first copied into one
    // buffer, so that they go as one record in one write. One write at a time.
    template <class ConstBuffers>
    boost::asio::awaitable<result> write(const ConstBuffers& buffers) {
        constexpr auto use_tuple = boost::asio::as_tuple(boost::asio::use_awaitable);
        if (!tls_) co_return co_await boost::asio::async_write(socket_, buffers, use_tuple);
        const std::size_t total = boost::asio::buffer_size(buffers);
        if (total <= gather_limit && pieces(buffers) > 1) {
            gathered_.resize(total);
            boost::asio::buffer_copy(boost::asio::buffer(gathered_), buffers);
            co_return co_await tls_->write_all(boost::asio::buffer(gathered_));
        }
        std::size_t done = 0;
        for (auto it = boost::asio::buffer_sequence_begin(buffers); it != boost::asio::buffer_sequence_end(buffers);
             ++it) {
            auto [ec, n] = co_await tls_->write_all(boost::asio::const_buffer(*it));
            done += n;
            if (ec) co_return result{ec, done};
        }
        co_return result{boost::system::error_code(), done};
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
