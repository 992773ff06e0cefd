#include "connection.hpp"

#include "fflight/tls_socket_bio.hpp"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include <arpa/inet.h>
#include <openssl/err.h>
#include <openssl/ssl.h>
#include <openssl/x509v3.h>

namespace fflight::client {

namespace {

int remaining_ms(connection::clock::time_point deadline) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - connection::clock::now());
    return left.count() <= 0 ? 0 : static_cast<int>(std::min<long long>(left.count(), 1 << 30));
}

void wait_for(int fd, short events, connection::clock::time_point deadline, const char* what) {
    for (;;) {
        pollfd p{fd, events, 0};
        const int n = ::poll(&p, 1, remaining_ms(deadline));
        if (n > 0) return;
        if (n == 0) throw std::runtime_error(std::string("timed out ") + what);
        if (errno != EINTR) throw std::runtime_error(std::string("poll: ") + std::strerror(errno));
    }
}

}  // namespace

server_address server_address::parse(const std::string& text) {
    if (text.find(',') != std::string::npos)
        throw std::invalid_argument("server '" + text + "': one HOST:PORT expected, not a list");
    const auto colon = text.rfind(':');
    if (colon == std::string::npos) throw std::invalid_argument("server '" + text + "': expected HOST:PORT");
    server_address a;
    a.host = text.substr(0, colon);
    if (a.host.size() >= 2 && a.host.front() == '[' && a.host.back() == ']')
        a.host = a.host.substr(1, a.host.size() - 2);
    if (a.host.empty()) a.host = "127.0.0.1";
    const std::string port = text.substr(colon + 1);
    char* end = nullptr;
    const unsigned long p = std::strtoul(port.c_str(), &end, 10);
    if (port.empty() || *end != '\0' || p == 0 || p > 65535) {
        throw std::invalid_argument("server '" + text + "': '" + port + "' is not a port");
    }
    a.port = static_cast<std::uint16_t>(p);
    return a;
}

std::vector<server_address> server_address::parse_list(const std::string& text) {
    std::vector<server_address> out;
    std::size_t pos = 0;
    while (pos <= text.size()) {
        const auto comma = text.find(',', pos);
        const std::string item = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
        if (!item.empty()) out.push_back(parse(item));
        if (comma == std::string::npos) break;
        pos = comma + 1;
    }
    if (out.empty()) throw std::invalid_argument("no server given");
    return out;
}

std::string server_address::to_string() const {
    return (host.find(':') != std::string::npos ? "[" + host + "]" : host) + ":" + std::to_string(port);
}

connection::connection(connection&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      ssl_(std::exchange(other.ssl_, nullptr)),
      ssl_lock_(std::move(other.ssl_lock_)),
      handshake_time_(other.handshake_time_),
      peer_(std::move(other.peer_)),
      buffer_(std::move(other.buffer_)),
      begin_(std::exchange(other.begin_, 0)),
      end_(std::exchange(other.end_, 0)),
      draining_(std::exchange(other.draining_, false)) {}

connection& connection::operator=(connection&& other) noexcept {
    if (this != &other) {
        close();
        fd_ = std::exchange(other.fd_, -1);
        ssl_ = std::exchange(other.ssl_, nullptr);
        ssl_lock_ = std::move(other.ssl_lock_);
        handshake_time_ = other.handshake_time_;
        peer_ = std::move(other.peer_);
        buffer_ = std::move(other.buffer_);
        begin_ = std::exchange(other.begin_, 0);
        end_ = std::exchange(other.end_, 0);
        draining_ = std::exchange(other.draining_, false);
    }
    return *this;
}

connection::~connection() { close(); }

void connection::close() {
    // No close_notify: every message is framed, so a cut-short stream shows as an incomplete message.
    SSL_free(static_cast<SSL*>(ssl_));
    ssl_ = nullptr;
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
}

connection connection::open(const server_address& address, std::chrono::milliseconds timeout) {
    return open(address, timeout, default_tls());
}

connection connection::open(const server_address& address, std::chrono::milliseconds timeout,
                            const std::shared_ptr<const tls_client_context>& tls) {
    const auto deadline = clock::now() + timeout;
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    addrinfo* found = nullptr;
    const std::string port = std::to_string(address.port);
    if (const int rc = ::getaddrinfo(address.host.c_str(), port.c_str(), &hints, &found); rc != 0) {
        throw std::runtime_error("cannot resolve " + address.to_string() + ": " + ::gai_strerror(rc));
    }
    std::string last_error = "no address";
    for (addrinfo* ai = found; ai; ai = ai->ai_next) {
        const int fd = ::socket(ai->ai_family, ai->ai_socktype | SOCK_CLOEXEC | SOCK_NONBLOCK, ai->ai_protocol);
        if (fd < 0) continue;
        int rc = ::connect(fd, ai->ai_addr, ai->ai_addrlen);
        if (rc != 0 && errno == EINPROGRESS) {
            try {
                wait_for(fd, POLLOUT, deadline, ("connecting to " + address.to_string()).c_str());
                int err = 0;
                socklen_t len = sizeof err;
                ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
                rc = err == 0 ? 0 : -1;
                errno = err;
            } catch (const std::exception& e) {
                last_error = e.what();
                ::close(fd);
                continue;
            }
        }
        if (rc == 0) {
            ::freeaddrinfo(found);
            const int one = 1;
            ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
            connection c(fd);
            c.peer_ = address.to_string();
            c.buffer_.resize(1 << 16);
            if (tls) c.handshake(*tls, address.host, deadline);
            return c;
        }
        last_error = std::strerror(errno);
        ::close(fd);
    }
    ::freeaddrinfo(found);
    throw std::runtime_error("cannot connect to " + address.to_string() + ": " + last_error);
}

void connection::handshake(const tls_client_context& tls, const std::string& host, clock::time_point deadline) {
    const auto started = clock::now();
    ERR_clear_error();
    SSL* ssl = SSL_new(static_cast<SSL_CTX*>(tls.native()));
    if (!ssl) throw std::runtime_error("TLS: " + tls_error_text());
    ssl_ = ssl;
    ssl_lock_ = std::make_unique<std::mutex>();
    // Through fflight's socket BIO: OpenSSL's writes with write(2), and a server gone would raise SIGPIPE.
    if (!attach_socket(ssl, fd_)) throw std::runtime_error("TLS: " + tls_error_text());
    tls.prepare(ssl, host);
    for (;;) {
        const int rc = SSL_connect(ssl);
        if (rc == 1) break;
        const int err = SSL_get_error(ssl, rc);
        if (err == SSL_ERROR_WANT_READ || err == SSL_ERROR_WANT_WRITE) {
            wait_for(fd_, err == SSL_ERROR_WANT_READ ? POLLIN : POLLOUT, deadline,
                     ("in the TLS handshake with " + peer_).c_str());
            continue;
        }
        const long verify = SSL_get_verify_result(ssl);
        std::string why;
        if (verify != X509_V_OK) {
            why = std::string("the server's certificate is refused: ") + X509_verify_cert_error_string(verify) +
                  " (see --tls-ca, --tls-server-name)";
        } else if (err == SSL_ERROR_SSL) {
            why = tls_error_text();
        } else {
            why = "the server closed the connection (is it serving TLS? fflightd --tls-cert)";
        }
        ERR_clear_error();
        throw std::runtime_error("TLS handshake with " + peer_ + " failed: " + why);
    }
    handshake_time_ = clock::now() - started;
}

long connection::send_some(const void* data, std::size_t size, short& wait) {
    wait = 0;
    if (!ssl_) {
        const ssize_t n = ::send(fd_, data, size, MSG_NOSIGNAL);
        if (n >= 0) return n;
        if (errno == EINTR) return -1;
        if (errno == EAGAIN) {
            wait = POLLOUT;
            return -1;
        }
        throw std::runtime_error(std::string("send: ") + std::strerror(errno));
    }
    auto* ssl = static_cast<SSL*>(ssl_);
    int n = 0, err = 0;
    {
        const std::lock_guard hold(*ssl_lock_);
        ERR_clear_error();
        n = SSL_write(ssl, data, static_cast<int>(std::min<std::size_t>(size, 1 << 30)));
        if (n > 0) return n;
        err = SSL_get_error(ssl, n);
    }
    if (err == SSL_ERROR_WANT_READ || err == SSL_ERROR_WANT_WRITE) {
        wait = err == SSL_ERROR_WANT_READ ? POLLIN : POLLOUT;
        return -1;
    }
    if (err == SSL_ERROR_SYSCALL && errno != 0) throw std::runtime_error(std::string("send: ") + std::strerror(errno));
    throw std::runtime_error("TLS error sending to " + peer_ + ": " + tls_error_text());
}

long connection::receive_some(void* data, std::size_t size, short& wait) {
    wait = 0;
    if (!ssl_) {
        const ssize_t n = ::recv(fd_, data, size, 0);
        if (n >= 0) return n;
        if (errno == EINTR) return -1;
        if (errno == EAGAIN) {
            wait = POLLIN;
            return -1;
        }
        throw std::runtime_error(std::string("recv: ") + std::strerror(errno));
    }
    auto* ssl = static_cast<SSL*>(ssl_);
    int n = 0, err = 0;
    {
        const std::lock_guard hold(*ssl_lock_);
        ERR_clear_error();
        n = SSL_read(ssl, data, static_cast<int>(std::min<std::size_t>(size, 1 << 30)));
        if (n > 0) return n;
        err = SSL_get_error(ssl, n);
    }
    if (err == SSL_ERROR_ZERO_RETURN) return 0;
    if (err == SSL_ERROR_WANT_READ || err == SSL_ERROR_WANT_WRITE) {
        wait = err == SSL_ERROR_WANT_READ ? POLLIN : POLLOUT;
        return -1;
    }
    if (err == SSL_ERROR_SYSCALL) {
        if (errno == 0) return 0;
        throw std::runtime_error(std::string("recv: ") + std::strerror(errno));
    }
    throw std::runtime_error("TLS error from " + peer_ + ": " + tls_error_text());
}

void connection::send_all(const void* data, std::size_t size, clock::time_point deadline, const progress& on_progress,
                          std::size_t done, std::size_t total) {
    const char* p = static_cast<const char*>(data);
    while (size > 0) {
        short wait = 0;
        const long n = send_some(p, on_progress ? std::min<std::size_t>(size, 1 << 20) : size, wait);
        if (n > 0) {
            p += n;
            size -= static_cast<std::size_t>(n);
            done += static_cast<std::size_t>(n);
            if (on_progress) on_progress(done, total);
        } else if (wait != 0) {
            wait_for(fd_, wait, deadline, "sending");
        }
    }
}

void connection::send(std::string_view bytes, std::chrono::milliseconds timeout, const progress& on_progress) {
    send_all(bytes.data(), bytes.size(), clock::now() + timeout, on_progress, 0, bytes.size());
}

void connection::send(const binary_message& message, std::chrono::milliseconds timeout, const progress& on_progress) {
    const auto deadline = clock::now() + timeout;
    const std::size_t total = message.size();
    std::size_t done = 0;
    send_all(message.head.data(), message.head.size(), deadline, on_progress, done, total);
    done += message.head.size();
    for (const auto& s : message.sections) {
        send_all(s.data(), s.size(), deadline, on_progress, done, total);
        done += s.size();
    }
}

bool connection::fill(std::size_t bytes, clock::time_point deadline) {
    while (end_ - begin_ < bytes) {
        if (buffer_.size() - begin_ < bytes) {
            std::vector<char> bigger(std::max(bytes, buffer_.size() * 2));
            std::memcpy(bigger.data(), buffer_.data() + begin_, end_ - begin_);
            end_ -= begin_;
            begin_ = 0;
            buffer_ = std::move(bigger);
        } else if (end_ == buffer_.size()) {
            std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
            end_ -= begin_;
            begin_ = 0;
        }
        short wait = 0;
        const long n = receive_some(buffer_.data() + end_, buffer_.size() - end_, wait);
        if (n > 0) {
            end_ += static_cast<std::size_t>(n);
        } else if (n == 0) {
            return false;
        } else if (wait != 0) {
            wait_for(fd_, wait, deadline, "waiting for the server's response");
        }
    }
    return true;
}

void connection::read_exact(std::byte* dst, std::size_t bytes, clock::time_point deadline, const progress& on_progress,
                            std::size_t done, std::size_t total) {
    const std::size_t buffered = std::min(bytes, end_ - begin_);
    std::memcpy(dst, buffer_.data() + begin_, buffered);
    begin_ += buffered;
    std::size_t got = buffered;
    while (got < bytes) {
        short wait = 0;
        const long n = receive_some(dst + got, bytes - got, wait);
        if (n > 0) {
            got += static_cast<std::size_t>(n);
            if (on_progress) on_progress(done + got, total);
        } else if (n == 0) {
            throw std::runtime_error("the server closed the connection in the middle of a response");
        } else if (wait != 0) {
            wait_for(fd_, wait, deadline, "waiting for the server's response");
        }
    }
}

raw_message connection::receive_raw(std::chrono::milliseconds timeout, const progress& on_progress) {
    const auto deadline = clock::now() + timeout;
    for (;;) {
        raw_message m = receive_message(deadline, on_progress);
        if (!is_draining_notice(m)) return m;
        draining_ = true;  // not an answer: the one sent for is still due
    }
}

bool connection::is_draining_notice(const raw_message& m) {
    // The server writes it as `{"id":null,"ok":false,"error":{...,"notice":"draining"}}`; an
    // answer of id null is an error of a request the server could not read: decode only those.
    if (m.encoding != wire_encoding::json || !m.text.starts_with("{\"id\":null")) return false;
    try {
        return decode_json_response(m.text).notice == "draining";
    } catch (const error&) {
        return false;
    }
}

raw_message connection::receive_message(clock::time_point deadline, const progress& on_progress) {
    raw_message m;
    if (!fill(1, deadline)) throw std::runtime_error("the server closed the connection");
    if (fill(4, deadline) && std::memcmp(buffer_.data() + begin_, binary::magic.data(), 4) == 0) {
        m.encoding = wire_encoding::binary;
        if (!fill(binary::header_bytes, deadline)) throw std::runtime_error("the server closed the connection");
        const binary::header h = binary::parse_header(std::span<const unsigned char, binary::header_bytes>(
            reinterpret_cast<const unsigned char*>(buffer_.data() + begin_), binary::header_bytes));
        begin_ += binary::header_bytes;
        const std::size_t table = h.section_count * binary::section_entry_bytes;
        if (!fill(table + h.envelope_bytes, deadline)) throw std::runtime_error("the server closed the connection");
        m.sections = binary::parse_sections(
            std::span<const unsigned char>(reinterpret_cast<const unsigned char*>(buffer_.data() + begin_), table),
            h.section_count);
        begin_ += table;
        m.text.assign(buffer_.data() + begin_, h.envelope_bytes);
        begin_ += h.envelope_bytes;
        m.bytes = binary::header_bytes + table + h.envelope_bytes;
        std::size_t total = m.bytes;
        for (const auto& s : m.sections) total += s.bytes;
        for (const auto& s : m.sections) {
            const bool u8 = s.format == binary::section_format::unorm8;
            m.colors.format = u8 ? color_format::unorm8 : color_format::float32;
            m.colors.vertex_count = s.bytes / lit_colors::bytes_per_vertex(m.colors.format);
            host_buffer b = lit_colors::output_buffer(m.colors.format, m.colors.vertex_count);
            read_exact(b.data(), s.bytes, deadline, on_progress, m.bytes, total);
            m.bytes += s.bytes;
            switch (s.kind) {
                case binary::section_kind::front:
                    m.colors.front = std::move(b);
                    break;
                case binary::section_kind::back:
                    m.colors.back = std::move(b);
                    break;
                case binary::section_kind::front_secondary:
                    m.colors.front_secondary = std::move(b);
                    break;
                case binary::section_kind::back_secondary:
                    m.colors.back_secondary = std::move(b);
                    break;
                default:
                    throw std::runtime_error("unexpected section in a response");
            }
        }
        return m;
    }
    // A JSON line.
    std::size_t scanned = 0;  // bytes after begin_ without '\n' (fill() may move begin_)
    for (;;) {
        const std::size_t scan = begin_ + scanned;
        const void* nl = std::memchr(buffer_.data() + scan, '\n', end_ - scan);
        if (nl) {
            const auto pos = static_cast<std::size_t>(static_cast<const char*>(nl) - buffer_.data());
            m.text.assign(buffer_.data() + begin_, pos - begin_);
            m.bytes = pos - begin_ + 1;
            begin_ = pos + 1;
            return m;
        }
        scanned = end_ - begin_;
        if (on_progress) on_progress(scanned, 0);
        if (!fill(end_ - begin_ + 1, deadline)) throw std::runtime_error("the server closed the connection mid-line");
    }
}

response connection::receive(std::chrono::milliseconds timeout, const progress& on_progress) {
    raw_message m = receive_raw(timeout, on_progress);
    try {
        if (m.encoding == wire_encoding::json) return decode_json_response(m.text);
        return decode_binary_response(m.text, std::move(m.colors));
    } catch (const error& e) {
        throw std::runtime_error(not_fflight(peer_.empty() ? "the server" : peer_, m.text) + ": " + e.what());
    }
}

std::string not_fflight(const std::string& peer, std::string_view answer) {
    std::string shown;
    for (const char ch : answer.substr(0, 60)) shown += ch >= ' ' && ch < 127 ? ch : '?';
    while (!shown.empty() && shown.back() == '?') shown.pop_back();  // a line's '\r'
    return peer + " does not speak fflight's protocol (it answered \"" + shown +
           (answer.size() > 60 ? "...\")" : "\")");
}

bool connection::closed_by_peer(std::chrono::milliseconds timeout) {
    const auto deadline = clock::now() + timeout;
    try {
        for (;;) {
            begin_ = end_ = 0;
            if (!fill(1, deadline)) return true;
        }
    } catch (const std::exception&) {
        return false;
    }
}

std::string connection::tls_cipher() const {
    if (!ssl_) return "";
    const char* name = SSL_get_cipher_name(static_cast<SSL*>(ssl_));
    return name ? name : "";
}

bool connection::wait_closed(std::chrono::milliseconds timeout, std::string* seen) {
    const auto deadline = clock::now() + timeout;
    if (seen) seen->append(buffer_.data() + begin_, end_ - begin_);
    begin_ = end_ = 0;
    char chunk[4096];
    for (;;) {
        short wait = 0;
        long n = 0;
        try {
            n = receive_some(chunk, sizeof chunk, wait);
        } catch (const std::exception&) {
            return true;  // reset, or a TLS alert or truncation
        }
        if (n == 0) return true;
        if (n > 0) {
            if (seen) seen->append(chunk, static_cast<std::size_t>(n));
            continue;
        }
        if (wait == 0) continue;  // EINTR
        pollfd p{fd_, wait, 0};
        const int r = ::poll(&p, 1, remaining_ms(deadline));
        if (r == 0) return false;
        if (r < 0 && errno != EINTR) return false;
    }
}

}  // namespace fflight::client
