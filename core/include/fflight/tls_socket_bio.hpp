// OpenSSL on a TCP socket's descriptor, without SIGPIPE. Header-only (OpenSSL):
// fflight_core does not link it; the server and the client, which include it, do.
#pragma once

#include <sys/socket.h>

#include <cerrno>
#include <cstddef>
#include <cstdint>

#include <openssl/bio.h>
#include <openssl/ssl.h>

namespace fflight {

// The BIO through which OpenSSL reads and writes a TCP socket, for the
// server's and fflight bench's TLS (tls_socket) and fflight's blocking
// connection (client/connection.cpp).
// OpenSSL's own socket BIO writes with write(2), so a peer gone raises
// SIGPIPE, which would end the process; this one sends with MSG_NOSIGNAL
// (EPIPE instead), as Asio's own writes do. The descriptor is the BIO's data.
inline int bio_descriptor(BIO* b) { return static_cast<int>(reinterpret_cast<std::intptr_t>(BIO_get_data(b))); }

inline BIO_METHOD* socket_bio_method() {
    static BIO_METHOD* const method = [] {
        BIO_METHOD* m = BIO_meth_new(BIO_get_new_index() | BIO_TYPE_SOURCE_SINK, "fflight socket");
        if (!m) return m;
        BIO_meth_set_write_ex(m, [](BIO* b, const char* data, std::size_t size, std::size_t* written) -> int {
            BIO_clear_retry_flags(b);
            const ssize_t n = ::send(bio_descriptor(b), data, size, MSG_NOSIGNAL);
            if (n >= 0) {
                *written = static_cast<std::size_t>(n);
                return 1;
            }
            if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) BIO_set_retry_write(b);
            return 0;
        });
        BIO_meth_set_read_ex(m, [](BIO* b, char* data, std::size_t size, std::size_t* got) -> int {
            BIO_clear_retry_flags(b);
            const ssize_t n = ::recv(bio_descriptor(b), data, size, 0);
            if (n > 0) {
                *got = static_cast<std::size_t>(n);
                return 1;
            }
            if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) BIO_set_retry_read(b);
            return 0;  // 0 bytes with no retry: the end of the stream (errno 0)
        });
        BIO_meth_set_ctrl(m, [](BIO*, int cmd, long, void*) -> long { return cmd == BIO_CTRL_FLUSH ? 1 : 0; });
        return m;
    }();
    return method;
}

// `ssl` reads and writes the socket `fd` through socket_bio_method(); false
// when OpenSSL cannot make the BIO (its error queue says why).
inline bool attach_socket(SSL* ssl, int fd) {
    BIO* bio = socket_bio_method() ? BIO_new(socket_bio_method()) : nullptr;
    if (!bio) return false;
    BIO_set_data(bio, reinterpret_cast<void*>(static_cast<std::intptr_t>(fd)));
    BIO_set_init(bio, 1);
    SSL_set_bio(ssl, bio, bio);  // the SSL object owns it
    return true;
}

}  // namespace fflight
