// TLS on fflightd's job port, end to end on 127.0.0.1, with certificates
// made once per run by scripts/make_test_certs.sh: jobs in both encodings,
// mutual TLS accepted and refused, the wrong CA on the client, plaintext
// and TLS crossed both ways, a stalled handshake, a SIGHUP reload, and bad
// key files refused at start. Three servers in all (mutual TLS, plain, the
// reload's), the bad-key ones exit before they build a device.
#include <signal.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <charconv>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <thread>

#include <openssl/pem.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>

#include "config.hpp"
#include "connection.hpp"
#include "fflight/random_scene.hpp"
#include "server_process.hpp"
#include "test_support.hpp"
#include "tls_client.hpp"
#include "tls_context.hpp"
#include "tls_test_support.hpp"

using namespace fflight;
using namespace fflight::test;
using Catch::Matchers::Contains;
using client::connection;
using client::tls_client_context;
using client::tls_options;

namespace {

const std::chrono::milliseconds io_timeout = [] {
    const char* v = std::getenv("FFLIGHT_TEST_IO_TIMEOUT");
    const long seconds = v && *v ? std::strtol(v, nullptr, 10) : 0;
    return std::chrono::milliseconds(seconds > 0 ? seconds * 1000 : 60000);
}();

// A legitimate handshake takes milliseconds, even under the sanitizers (OpenSSL is not instrumented).
const std::vector<std::string> common_args = {"--device", "reference", "--tls-handshake-timeout", "3s"};

// Polls `done` every 10 ms until it holds or io_timeout passes.
template <class F>
bool eventually(F done) {
    const auto deadline = std::chrono::steady_clock::now() + io_timeout;
    while (!done()) {
        if (std::chrono::steady_clock::now() >= deadline) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return true;
}

server_process start(std::vector<std::string> args) {
    args.insert(args.begin(), common_args.begin(), common_args.end());
    return server_process::start(args);
}

// TLS with client certificates from the test CA, named fflight-client.
server_process& mutual_server() {
    static server_process s = start({"--tls-cert", cert("server.pem"), "--tls-key", cert("server.key"),
                                     "--tls-client-ca", cert("ca.pem"), "--tls-allowed-subject", "fflight-client"});
    return s;
}

server_process& plain_server() {
    static server_process s = server_process::start({"--device", "reference"});
    return s;
}

job small_job(std::uint64_t seed, std::size_t vertices = 64) {
    std::mt19937_64 rng(seed);
    random_scene_options o;
    o.vertices = vertices;
    o.allow_unorm8 = false;
    job j = random_job(rng, o);
    if (j.scene.lights.size() > 2) j.scene.lights.resize(2);
    return j;
}

// One job over `c` in `encoding`, its colors checked against the reference.
void run_job(connection& c, wire_encoding encoding, std::uint64_t seed) {
    const job j = small_job(seed);
    if (encoding == wire_encoding::json) {
        c.send(encode_json_request("1", j), io_timeout);
    } else {
        c.send(encode_binary_request("1", j), io_timeout);
    }
    const response r = c.receive(io_timeout);
    INFO(to_string(r.code) << " " << r.message);
    REQUIRE(r.ok);
    REQUIRE(r.colors.has_value());
    const lit_colors expected = run_reference(j);
    CHECK(compare(expected, *r.colors).worst <= color_tolerance);
}

double stat(connection& c, const std::string& name) {
    c.send(encode_simple_request("7", op_kind::stats), io_timeout);
    const response r = c.receive(io_timeout);
    INFO("stats answered: " << r.ok << " " << to_string(r.code) << " " << r.message << " op " << to_string(r.op));
    REQUIRE(std::holds_alternative<stats_snapshot>(r.body));
    for (const auto& [n, v] : std::get<stats_snapshot>(r.body).values) {
        if (n == name) return v;
    }
    FAIL("no " << name << " in stats");
    return 0;
}

// What goes wrong for a client with `tls` on the mutual-TLS server: its
// handshake, or (TLS 1.3 verifies the client's certificate after the
// client's side is done) its first exchange. Empty when nothing does.
std::string refusal(const std::shared_ptr<const tls_client_context>& tls) {
    try {
        connection c = connection::open(mutual_server().address(), io_timeout, tls);
        c.send(encode_simple_request("8", op_kind::health), io_timeout);
        c.receive(io_timeout);
    } catch (const std::exception& e) {
        return e.what();
    }
    return "";
}

// fflightd's exit status with `args` (it should refuse them before building a device), its stderr in `err`.
int exit_status(const std::vector<std::string>& args, std::string& err) {
    const char* exe = std::getenv("FFLIGHTD");
    REQUIRE(exe);
    const std::string log = cert_dir() + "/refused.log";
    std::string command = std::string("'") + exe + "' --listen 127.0.0.1:0 --device reference";
    for (const auto& a : args) command += " '" + a + "'";
    command += " >/dev/null 2>'" + log + "' </dev/null";
    const int status = std::system(command.c_str());
    std::ifstream f(log);
    err.assign(std::istreambuf_iterator<char>(f), {});
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

}  // namespace

TEST_CASE("TLS options: the certificate needs its key, client CAs need TLS", "[tls]") {
    auto parse = [](std::vector<std::string> args) {
        args.insert(args.begin(), "fflightd");
        std::vector<char*> argv;
        for (auto& a : args) argv.push_back(a.data());
        const server::config c = server::config::parse(static_cast<int>(argv.size()), argv.data());
        server::check_tls_options(c);
        return c;
    };
    CHECK_THROWS_WITH(parse({"--tls-cert", "a.pem"}), Contains("--tls-key"));
    CHECK_THROWS_WITH(parse({"--tls-client-ca", "ca.pem"}), Contains("need TLS on"));
    CHECK_THROWS_WITH(parse({"--tls-cert", "a", "--tls-key", "b", "--tls-allowed-subject", "x"}),
                      Contains("--tls-client-ca"));
    CHECK_THROWS_WITH(parse({"--tls-min-version", "1.1"}), Contains("not 1.2 or 1.3"));
    const auto c = parse({"--tls-cert", "a", "--tls-key", "b", "--tls-client-ca", "ca", "--tls-allowed-subject", "x",
                          "--tls-allowed-subject", "y,z"});
    CHECK(c.tls());
    CHECK(c.tls_allowed_subjects == std::vector<std::string>{"x", "y", "z"});
}

TEST_CASE("TLS subjects: a certificate's CN and DNS names, matched without case", "[tls]") {
    FILE* f = std::fopen(cert("unlisted-client.pem").c_str(), "r");
    REQUIRE(f);
    X509* x = PEM_read_X509(f, nullptr, nullptr, nullptr);
    std::fclose(f);
    REQUIRE(x);
    const std::vector<std::string> names = server::certificate_names(x);
    X509_free(x);
    CHECK(names == std::vector<std::string>{"stranger", "stranger"});  // the CN, then the DNS name
    CHECK(server::subject_allowed(names, {"fflight-client", "Stranger"}));
    CHECK_FALSE(server::subject_allowed(names, {"fflight-client"}));
    CHECK_FALSE(server::subject_allowed({}, {"stranger"}));
}

TEST_CASE("TLS: jobs in both encodings, with a client certificate", "[tls]") {
    connection c = connection::open(mutual_server().address(), io_timeout, client_tls("ca", "client"));
    CHECK(c.tls());
    CHECK(c.handshake_time().count() > 0);
    for (std::uint64_t k = 0; k < 3; ++k) {
        run_job(c, wire_encoding::json, 10 + k);
        run_job(c, wire_encoding::binary, 20 + k);
    }
}

TEST_CASE("TLS: one thread sends while another receives on one connection", "[tls]") {
    // One SSL object carries both directions: without the connection's lock, TSan sees
    // SSL_write and SSL_read race on OpenSSL's buffers (and a plain build can crash).
    connection c = connection::open(mutual_server().address(), io_timeout, client_tls("ca", "client"));
    constexpr std::uint64_t jobs = 300;
    std::string requests;
    for (std::uint64_t k = 0; k < jobs; ++k)
        requests += encode_json_request(client::request_id(k), small_job(1000 + k % 7));
    std::thread sender([&] { c.send(requests, io_timeout); });
    // Answers come in completion order (docs/PROTOCOL.md): each id once, each job's colors right.
    std::set<std::string> good;
    for (std::uint64_t k = 0; k < jobs; ++k) {
        const response r = c.receive(io_timeout);
        std::uint64_t id = jobs;
        std::from_chars(r.id.data(), r.id.data() + r.id.size(), id);
        if (r.ok && r.colors && id < jobs &&
            compare(run_reference(small_job(1000 + id % 7)), *r.colors).worst <= color_tolerance)
            good.insert(r.id);
        else
            UNSCOPED_INFO("answer " << k << ": id " << r.id << " " << to_string(r.code) << " " << r.message);
    }
    sender.join();
    CHECK(good.size() == jobs);
}

TEST_CASE("TLS: AES-128-GCM comes first, the server's order winning over the client's", "[tls]") {
    // fflight's own context offers it first in TLS 1.3 (OpenSSL's default: AES-256-GCM).
    const auto ours = client_tls("ca", "client");
    const STACK_OF(SSL_CIPHER)* offered = SSL_CTX_get_ciphers(static_cast<SSL_CTX*>(ours->native()));
    REQUIRE(sk_SSL_CIPHER_num(offered) > 0);
    CHECK(std::string(SSL_CIPHER_get_name(sk_SSL_CIPHER_value(offered, 0))) == "TLS_AES_128_GCM_SHA256");
    {
        connection c = connection::open(mutual_server().address(), io_timeout, ours);
        CHECK(c.tls_cipher() == "TLS_AES_128_GCM_SHA256");
    }
    // A client that prefers AES-256-GCM gets AES-128-GCM all the same: fflightd's order.
    const auto other = client_tls("ca", "client");
    REQUIRE(SSL_CTX_set_ciphersuites(static_cast<SSL_CTX*>(other->native()),
                                     "TLS_AES_256_GCM_SHA384:TLS_AES_128_GCM_SHA256") == 1);
    connection c = connection::open(mutual_server().address(), io_timeout, other);
    CHECK(c.tls_cipher() == "TLS_AES_128_GCM_SHA256");
    run_job(c, wire_encoding::binary, 31);
}

TEST_CASE("TLS: client certificates refused without one, from another CA, expired, not on the list", "[tls]") {
    connection watcher = connection::open(mutual_server().address(), io_timeout, client_tls("ca", "client"));
    const double before = stat(watcher, "tls_handshake_failures");
    for (const char* identity : {"", "other-client", "expired-client", "unlisted-client"}) {
        INFO("client certificate: " << (*identity ? identity : "none"));
        CHECK_FALSE(refusal(client_tls("ca", identity)).empty());
    }
    // Each refusal is counted once its handshake has failed on the server's side.
    double after = before;
    eventually([&] { return (after = stat(watcher, "tls_handshake_failures")) >= before + 4; });
    CHECK(after == before + 4);
    const std::string log = mutual_server().log();
    CHECK_THAT(log, Contains("none of its names (stranger,stranger) is on --tls-allowed-subject") &&
                        Contains("certificate has expired"));
    run_job(watcher, wire_encoding::binary, 30);  // the good connection is unaffected
}

TEST_CASE("TLS: a client that trusts another CA refuses the server", "[tls]") {
    CHECK_THROWS_WITH(connection::open(mutual_server().address(), io_timeout, client_tls("other-ca", "client")),
                      Contains("TLS handshake") && Contains("certificate"));
}

TEST_CASE("TLS: plaintext on the TLS port is answered an error, and counted", "[tls]") {
    connection watcher = connection::open(mutual_server().address(), io_timeout, client_tls("ca", "client"));
    const double before = stat(watcher, "tls_plaintext_refused");
    connection plain = connection::open(mutual_server().address(), io_timeout, nullptr);
    plain.send(encode_simple_request("8", op_kind::health), io_timeout);
    const response r = plain.receive(io_timeout);
    CHECK_FALSE(r.ok);
    CHECK(r.code == error_code::parse_error);
    CHECK_THAT(r.message, Contains("this port speaks TLS"));
    CHECK(plain.closed_by_peer(io_timeout));
    CHECK(stat(watcher, "tls_plaintext_refused") == before + 1);
}

TEST_CASE("TLS: a TLS client on a plaintext port gets a clear error, and is counted", "[tls]") {
    connection watcher = plain_server().connect();
    const double before = stat(watcher, "tls_on_plain_refused");
    CHECK_THROWS_WITH(connection::open(plain_server().address(), io_timeout, client_tls("ca")),
                      Contains("TLS handshake") && Contains("is it serving TLS"));
    CHECK(stat(watcher, "tls_on_plain_refused") == before + 1);
}

TEST_CASE("TLS: a handshake never finished is closed at --tls-handshake-timeout", "[tls]") {
    connection watcher = connection::open(mutual_server().address(), io_timeout, client_tls("ca", "client"));
    const double before = stat(watcher, "tls_handshake_timeouts");
    // One sends nothing; one the start of a TLS record, and no more.
    connection silent = connection::open(mutual_server().address(), io_timeout, nullptr);
    connection partial = connection::open(mutual_server().address(), io_timeout, nullptr);
    partial.send(std::string("\x16\x03\x01", 3), io_timeout);
    CHECK(silent.closed_by_peer(io_timeout));
    CHECK(partial.closed_by_peer(io_timeout));
    CHECK(stat(watcher, "tls_handshake_timeouts") == before + 2);
}

TEST_CASE("TLS: SIGHUP reloads the certificates for new connections; open ones keep working", "[tls]") {
    const std::string dir = cert_dir() + "/reload";
    std::filesystem::create_directories(dir);
    auto put = [&](const std::string& from) {
        for (const char* ext : {".pem", ".key"}) {
            std::filesystem::copy_file(cert(from + ext), dir + "/server" + ext,
                                       std::filesystem::copy_options::overwrite_existing);
        }
        ::chmod((dir + "/server.key").c_str(), 0600);
    };
    put("server");
    server_process s = start({"--tls-cert", dir + "/server.pem", "--tls-key", dir + "/server.key"});
    connection old = connection::open(s.address(), io_timeout, client_tls("ca"));
    run_job(old, wire_encoding::json, 40);

    put("other-server");  // signed by the other CA
    s.signal(SIGHUP);
    REQUIRE(eventually([&] {
        try {
            connection::open(s.address(), io_timeout, client_tls("other-ca"));
            return true;
        } catch (const std::exception&) {
            return false;
        }
    }));
    CHECK_THROWS_WITH(connection::open(s.address(), io_timeout, client_tls("ca")), Contains("certificate"));
    run_job(old, wire_encoding::binary, 41);  // made before the reload, still served
    CHECK(stat(old, "tls_reloads") == 1);

    // A reload that fails keeps the certificates in use.
    std::ofstream(dir + "/server.pem") << "not a certificate\n";
    s.signal(SIGHUP);
    eventually([&] { return s.log().find("keeping the TLS certificates") != std::string::npos; });
    CHECK_THAT(s.log(), Contains("SIGHUP: keeping the TLS certificates in use"));
    connection after = connection::open(s.address(), io_timeout, client_tls("other-ca"));
    run_job(after, wire_encoding::json, 42);
}

TEST_CASE("TLS: bad certificate and key files are refused at start", "[tls]") {
    const std::string open_key = cert_dir() + "/open.key";
    std::filesystem::copy_file(cert("server.key"), open_key, std::filesystem::copy_options::overwrite_existing);
    ::chmod(open_key.c_str(), 0644);
    const std::string not_pem = cert_dir() + "/not.pem";
    std::ofstream(not_pem) << "hello\n";
    struct bad {
        std::vector<std::string> args;
        const char* says;
    };
    const std::vector<bad> cases = {
        {{"--tls-cert", cert("server.pem"), "--tls-key", cert_dir() + "/missing.key"}, "cannot read"},
        {{"--tls-cert", cert("server.pem"), "--tls-key", open_key}, "has mode 0644"},
        {{"--tls-cert", cert("server.pem"), "--tls-key", cert("client.key")}, "does not match the certificate"},
        {{"--tls-cert", not_pem, "--tls-key", cert("server.key")}, "no usable PEM certificate"},
        {{"--tls-cert", cert("server.pem"), "--tls-key", cert("server.key"), "--tls-client-ca", not_pem},
         "no usable PEM CA certificate"},
    };
    for (const bad& b : cases) {
        std::string err;
        const int status = exit_status(b.args, err);
        INFO(err);
        CHECK(status == 1);
        CHECK_THAT(err, Contains(b.says));
    }
}

TEST_CASE("TLS: fflight bench over TLS times the handshakes, and reconnects every N jobs", "[tls]") {
    const char* exe = std::getenv("FFLIGHT");
    REQUIRE(exe);
    const std::string out = cert_dir() + "/bench.out";
    const std::string command = std::string("'") + exe + "' bench --server " + mutual_server().address().to_string() +
                                " --tls-ca '" + cert("ca.pem") + "' --tls-cert '" + cert("client.pem") +
                                "' --tls-key '" + cert("client.key") +
                                "' --vertices 64 --lights 1 --concurrency 2 --warmup-requests 4 --requests 40"
                                " --reconnect-every 5 --no-progress >'" +
                                out + "' 2>&1 </dev/null";
    const int status = std::system(command.c_str());
    std::ifstream f(out);
    const std::string text{std::istreambuf_iterator<char>(f), {}};
    INFO(text);
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 0);
    // 44 jobs over 2 connections, a new one every 5 jobs: at least 44 / 5 handshakes, and the
    // reconnections are none of the failures' kind.
    CHECK_THAT(text, Contains("TLS handshakes: ") && Contains("0 errors, 0 reconnects"));
    const auto at = text.find("TLS handshakes: ");
    REQUIRE(at != std::string::npos);
    const unsigned long handshakes = std::stoul(text.substr(at + 16));
    CHECK(handshakes >= 44 / 5);
    CHECK(handshakes <= 44 / 5 + 2 + 2);
}
