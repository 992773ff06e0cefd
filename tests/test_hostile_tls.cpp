// The hostile input only TLS has, on the battery's TLS server (test_hostile_input.cpp
// compiled with FFLIGHT_HOSTILE_OVER_TLS, in the same executable): garbage
// where the ClientHello should be, a handshake stalled half-way, and after
// the handshake bytes that are no TLS record, a record that fails its
// authentication, a record cut short with the client still there or gone.
// Each is refused or closed, counted where the server counts it; the server
// stays up, and a job another connection has in flight meanwhile is
// answered with the reference's colors.
#include <poll.h>
#include <sys/socket.h>

#include <cerrno>
#include <map>
#include <memory>
#include <random>
#include <thread>

#include <openssl/err.h>
#include <openssl/ssl.h>

#include "test_hostile_support.hpp"
#include "tls_test_support.hpp"

using namespace fflight;
using namespace fflight::test;
using namespace fflight::hostile_test;
using namespace std::chrono_literals;

// test_hostile_input.cpp's server, over TLS with a handshake timeout of 3 s and a read timeout of 2 s.
server_process& hostile_battery_server();

namespace {

constexpr auto handshake_timeout = 3s;

double stat(connection& c, const std::string& name) {
    c.send(encode_simple_request("\"stats\"", op_kind::stats), io_timeout);
    const response r = c.receive(io_timeout);
    REQUIRE(std::holds_alternative<stats_snapshot>(r.body));
    for (const auto& [n, v] : std::get<stats_snapshot>(r.body).values) {
        if (n == name) return v;
    }
    FAIL("no " << name << " in stats");
    return 0;
}

// A job sent on `c` now and its answer checked later, when the hostile input is done.
class job_in_flight {
  public:
    explicit job_in_flight(connection& c) : c_(c), job_(make_job(base_seed + 500, 20000)) {
        c_.send(encode_binary_request("\"in-flight\"", job_), io_timeout);
    }
    void check() {
        const response r = c_.receive(io_timeout);
        INFO("the job in flight: " << describe(r));
        REQUIRE(r.ok);
        CHECK(r.id == "\"in-flight\"");
        REQUIRE(r.colors.has_value());
        const color_difference d = compare_to_reference(job_, *r.colors, color_tolerance);
        INFO(d.describe());
        CHECK(d.within(color_tolerance));
    }

  private:
    connection& c_;
    job job_;
};

std::string random_bytes(std::mt19937_64& rng, std::size_t n) {
    std::string s(n, '\0');
    for (auto& c : s) c = static_cast<char>(rng() & 0xff);
    return s;
}

// A TLS record header: content type, TLS 1.2's version, the length.
std::string record_header(std::uint8_t type, std::uint16_t length) {
    return std::string{static_cast<char>(type), '\x03', '\x03', static_cast<char>(length >> 8),
                       static_cast<char>(length & 0xff)};
}

// A TLS client whose records the test holds in its hands: OpenSSL over
// memory BIOs on a plain TCP connection, so that it can stop half-way
// through the handshake, or send part of a record, or bytes of its own.
class bio_client {
  public:
    explicit bio_client(const server_process& s)
        : tcp_(connection::open(s.address(), io_timeout, nullptr)), ctx_(SSL_CTX_new(TLS_client_method())) {
        REQUIRE(ctx_);
        SSL_CTX_set_verify(ctx_, SSL_VERIFY_NONE, nullptr);  // not what these cases are about
        ssl_ = SSL_new(ctx_);
        in_ = BIO_new(BIO_s_mem());
        out_ = BIO_new(BIO_s_mem());
        SSL_set_bio(ssl_, in_, out_);  // owned by ssl_ from here
        SSL_set_connect_state(ssl_);
    }
    ~bio_client() {
        SSL_free(ssl_);
        SSL_CTX_free(ctx_);
    }
    bio_client(const bio_client&) = delete;
    bio_client& operator=(const bio_client&) = delete;

    connection& tcp() { return tcp_; }

    // Sends the ClientHello, and no more.
    void client_hello() {
        REQUIRE(SSL_do_handshake(ssl_) != 1);
        send_raw(take_output());
    }
    // The whole handshake.
    void handshake() {
        const auto deadline = clock_type::now() + io_timeout;
        for (;;) {
            const int rc = SSL_do_handshake(ssl_);
            send_raw(take_output());
            if (rc == 1) return;
            const int err = SSL_get_error(ssl_, rc);
            INFO("handshake: " << client::tls_error_text());
            REQUIRE(err == SSL_ERROR_WANT_READ);
            REQUIRE(clock_type::now() < deadline);
            receive_raw();
        }
    }
    // `plaintext` as TLS records, not sent: the caller sends them, whole or in part.
    std::string seal(std::string_view plaintext) {
        std::size_t written = 0;
        REQUIRE(SSL_write_ex(ssl_, plaintext.data(), plaintext.size(), &written) == 1);
        REQUIRE(written == plaintext.size());
        return take_output();
    }
    void send_raw(std::string_view bytes) {
        while (!bytes.empty()) {
            const ssize_t n = ::send(tcp_.native_handle(), bytes.data(), bytes.size(), MSG_NOSIGNAL);
            if (n > 0) {
                bytes.remove_prefix(static_cast<std::size_t>(n));
                continue;
            }
            REQUIRE((n < 0 && (errno == EAGAIN || errno == EINTR)));
            pollfd p{tcp_.native_handle(), POLLOUT, 0};
            REQUIRE(::poll(&p, 1, 30000) >= 0);
        }
    }

  private:
    std::string take_output() {
        std::string s(static_cast<std::size_t>(BIO_ctrl_pending(out_)), '\0');
        if (!s.empty()) REQUIRE(BIO_read(out_, s.data(), static_cast<int>(s.size())) == static_cast<int>(s.size()));
        return s;
    }
    void receive_raw() {
        pollfd p{tcp_.native_handle(), POLLIN, 0};
        REQUIRE(::poll(&p, 1, 30000) == 1);
        char buf[16384];
        const ssize_t n = ::recv(tcp_.native_handle(), buf, sizeof buf, 0);
        REQUIRE(n > 0);
        REQUIRE(BIO_write(in_, buf, static_cast<int>(n)) == static_cast<int>(n));
    }

    connection tcp_;
    SSL_CTX* ctx_ = nullptr;
    SSL* ssl_ = nullptr;
    BIO* in_ = nullptr;   // from the server, to ssl_
    BIO* out_ = nullptr;  // from ssl_, to the server
};

}  // namespace

TEST_CASE("over TLS: garbage where the ClientHello should be is refused and counted", "[hostile][tls]") {
    server_process& s = hostile_battery_server();
    connection watcher = s.connect();
    const double plaintext_before = stat(watcher, "tls_plaintext_refused");
    const double failed_before = stat(watcher, "tls_handshake_failures");
    const double timeouts_before = stat(watcher, "tls_handshake_timeouts");
    job_in_flight other(watcher);
    std::mt19937_64 rng(base_seed + 600);
    // Not a TLS record at all (the first byte is no handshake record's): taken for plaintext.
    std::string not_tls = random_bytes(rng, 4096);
    not_tls[0] = 'x';
    // Application data before any handshake: no handshake record either.
    const std::string early_data = record_header(23, 64) + random_bytes(rng, 64);
    // Handshake records (the first byte says so) that OpenSSL refuses from their first bytes.
    const std::vector<std::string> handshake_garbage = {
        record_header(22, 512) + random_bytes(rng, 512),                 // a handshake record of random bytes
        record_header(22, 0xffff) + random_bytes(rng, 512),              // one declared longer than TLS allows
        std::string("\x16\x7f\x7f\x00\x40", 5) + random_bytes(rng, 64),  // of no TLS version
    };
    std::vector<connection> conns;
    for (const std::string& bytes : handshake_garbage) {
        conns.push_back(connection::open(s.address(), io_timeout, nullptr));
        conns.back().send(bytes, io_timeout);
    }
    connection plain = connection::open(s.address(), io_timeout, nullptr);
    plain.send(not_tls, io_timeout);
    connection early = connection::open(s.address(), io_timeout, nullptr);
    early.send(early_data, io_timeout);
    for (std::size_t k = 0; k < conns.size(); ++k) {
        INFO("garbage " << k);
        CHECK(conns[k].wait_closed(io_timeout));
    }
    std::string seen;
    CHECK(plain.wait_closed(io_timeout, &seen));
    CHECK(seen.find("this port speaks TLS") != std::string::npos);
    CHECK(early.wait_closed(io_timeout));
    other.check();
    // Refused for what they sent, not for the time they took (on a new
    // connection: the watcher may have reached its idle timeout meanwhile).
    watcher = s.connect();
    CHECK(stat(watcher, "tls_plaintext_refused") == plaintext_before + 2);
    CHECK(stat(watcher, "tls_handshake_failures") == failed_before + static_cast<double>(handshake_garbage.size()));
    CHECK(stat(watcher, "tls_handshake_timeouts") == timeouts_before);
    good_job(watcher);
    CHECK(alive(s.pid()));
}

TEST_CASE("over TLS: a handshake stalled after the ClientHello is closed at the handshake timeout", "[hostile][tls]") {
    server_process& s = hostile_battery_server();
    connection watcher = s.connect();
    const double before = stat(watcher, "tls_handshake_timeouts");
    bio_client stalled(s);
    const auto start = clock_type::now();
    stalled.client_hello();  // the server answers its flight, and waits for the client's Finished
    job_in_flight other(watcher);
    CHECK(stalled.tcp().wait_closed(io_timeout));
    const double took = std::chrono::duration<double>(clock_type::now() - start).count();
    INFO("closed after " << took << " s");
    CHECK(took >= std::chrono::duration<double>(handshake_timeout).count() - 0.5);
    other.check();
    watcher = s.connect();  // the watcher may have reached its idle timeout meanwhile
    CHECK(stat(watcher, "tls_handshake_timeouts") == before + 1);
    CHECK(alive(s.pid()));
}

TEST_CASE("over TLS: after the handshake, bytes that are no record, a forged record, a record cut short: closed",
          "[hostile][tls]") {
    server_process& s = hostile_battery_server();
    connection watcher = s.connect();
    job_in_flight other(watcher);
    std::mt19937_64 rng(base_seed + 700);
    const std::string request = encode_json_request("\"cut\"", make_job(base_seed + 701, 3000));
    REQUIRE(request.size() > 40000);  // three records or more
    std::vector<std::unique_ptr<bio_client>> clients;
    for (int k = 0; k < 5; ++k) {
        clients.push_back(std::make_unique<bio_client>(s));
        clients.back()->handshake();
    }
    clients[0]->send_raw(random_bytes(rng, 4096));                          // no record at all
    clients[1]->send_raw(record_header(23, 256) + random_bytes(rng, 256));  // its tag does not authenticate
    const std::string sealed = clients[2]->seal(request);
    clients[2]->send_raw(sealed.substr(0, sealed.size() / 2));  // the client still there: the read timeout
    const std::string sealed_too = clients[3]->seal(request);
    clients[3]->send_raw(sealed_too.substr(0, sealed_too.size() / 2));
    ::shutdown(clients[3]->tcp().native_handle(), SHUT_WR);  // the client gone mid-record
    // A record whose bytes are right but one flipped, after a whole request.
    std::string flipped = clients[4]->seal(request) + clients[4]->seal(request);
    flipped[flipped.size() - 20] ^= 0x01;
    clients[4]->send_raw(flipped);
    for (std::size_t k = 0; k < clients.size(); ++k) {
        INFO("client " << k);
        CHECK(clients[k]->tcp().wait_closed(io_timeout));
    }
    other.check();
    good_job_on_new_connection(s);
    CHECK(alive(s.pid()));
}
