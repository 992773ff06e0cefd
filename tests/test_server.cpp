// fflightd over TCP, started for real on 127.0.0.1 (port 0): both encodings
// against the reference, concurrency and pipelining, batching, the queue
// limit, every size limit and timeout, malformed and vanishing clients, and
// a graceful SIGTERM.
#include <signal.h>
#include <sys/socket.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <thread>

#include "connection.hpp"
#include "fflight/benchmark_scene.hpp"
#include "fflight/random_scene.hpp"
#include "fflight/reference.hpp"
#include "server_process.hpp"
#include "test_support.hpp"

using namespace fflight;
using namespace fflight::test;
using namespace std::chrono_literals;
using client::connection;

namespace {

constexpr std::uint64_t base_seed = 977;
// How long a test waits to send or receive one message: 60 s, or
// FFLIGHT_TEST_IO_TIMEOUT seconds (scripts/sanitize.sh gives instrumented
// builds 300: under TSan, 64 connections' pipelined jobs on 2 cores took a
// server over 60 s between two answers to one connection).
const std::chrono::milliseconds io_timeout = [] {
    const char* v = std::getenv("FFLIGHT_TEST_IO_TIMEOUT");
    const long seconds = v && *v ? std::strtol(v, nullptr, 10) : 0;
    return std::chrono::milliseconds(seconds > 0 ? seconds * 1000 : 60000);
}();

job make_job(std::uint64_t seed, std::size_t vertices, bool unorm8 = false) {
    std::mt19937_64 rng(seed);
    random_scene_options o;
    o.vertices = vertices;
    o.allow_unorm8 = unorm8;
    o.allow_unclamped = !unorm8;
    return random_job(rng, o);
}

// Sends the job; returns the bytes sent.
std::size_t send_job(connection& c, const job& j, wire_encoding enc, const std::string& id) {
    if (enc == wire_encoding::json) {
        const std::string message = encode_json_request(id, j);
        c.send(message, io_timeout);
        return message.size();
    }
    const binary_message message = encode_binary_request(id, j);
    c.send(message, io_timeout);
    return message.size();
}

float tolerance_for(const job& j) { return j.scene.output.format == color_format::unorm8 ? 1.0f : color_tolerance; }

// The response's colors against the reference's, skipping ill-conditioned vertices.
color_difference check(const job& j, const response& r) {
    INFO("response " << r.id << ": " << to_string(r.code) << " " << r.message);
    REQUIRE(r.ok);
    REQUIRE(r.colors.has_value());
    return compare_to_reference(j, *r.colors, tolerance_for(j));
}

// A small job with at most two lights (under every limit the tests set).
std::string small_job_json(const std::string& id, std::size_t vertices = 3) {
    job j = make_job(base_seed + vertices, vertices);
    if (j.scene.lights.size() > 2) j.scene.lights.resize(2);
    return encode_json_request(id, j);
}

job few_lights(job j) {
    if (j.scene.lights.size() > 2) j.scene.lights.resize(2);
    return j;
}

}  // namespace

TEST_CASE("JSON and binary jobs agree with the CPU reference", "[server]") {
    server_process s = server_process::start();
    connection c = s.connect();
    std::size_t k = 0;
    for (std::size_t vertices : {0, 1, 17, 1000, 4099, 100003}) {
        for (wire_encoding enc : {wire_encoding::json, wire_encoding::binary}) {
            for (bool unorm8 : {false, true}) {
                const job j = make_job(base_seed + k, vertices, unorm8);
                const std::string id = "\"job-" + std::to_string(k++) + "\"";
                send_job(c, j, enc, id);
                const response r = c.receive(io_timeout);
                INFO("vertices " << vertices << ", " << (enc == wire_encoding::json ? "json" : "binary")
                                 << (unorm8 ? ", unorm8" : "") << ": " << r.message);
                CHECK(r.id == id);
                const color_difference d = check(j, r);
                INFO(d.describe());
                CHECK(d.within(tolerance_for(j)));
                CHECK(r.vertices == vertices);
                CHECK(r.stats.device.rfind("opencl:", 0) == 0);
            }
        }
    }
}

TEST_CASE("--device reference serves the reference's colors exactly", "[server]") {
    server_process s = server_process::start({"--device", "reference"});
    connection c = s.connect();
    const job j = make_job(base_seed + 50, 333);
    send_job(c, j, wire_encoding::binary, "1");
    const response r = c.receive(io_timeout);
    CHECK(r.stats.device == "reference");
    CHECK(check(j, r).worst == 0.0f);
}

TEST_CASE("64 concurrent connections with pipelined jobs of mixed sizes are all answered correctly", "[server]") {
    server_process s = server_process::start();
    constexpr int clients = 64, per_client = 6;
    std::atomic<int> wrong{0}, answered{0};
    std::mutex report;
    std::vector<std::thread> threads;
    for (int t = 0; t < clients; ++t) {
        threads.emplace_back([&, t] {
            try {
                connection c = s.connect();
                std::map<std::string, job> sent;
                for (int k = 0; k < per_client; ++k) {
                    const std::uint64_t seed = base_seed + 1000 + static_cast<std::uint64_t>(t * per_client + k);
                    const std::size_t vertices = (seed * 2654435761u) % 5 == 0 ? 20000 : (seed * 7919) % 700;
                    job j = make_job(seed, vertices);
                    const std::string id = std::to_string(seed);
                    send_job(c, j, (t + k) % 2 ? wire_encoding::binary : wire_encoding::json, id);
                    sent.emplace(id, std::move(j));
                }
                for (int k = 0; k < per_client; ++k) {
                    const response r = c.receive(io_timeout);
                    const auto it = sent.find(r.id);
                    const bool ok =
                        r.ok && it != sent.end() && r.colors &&
                        compare_to_reference(it->second, *r.colors, color_tolerance).within(color_tolerance);
                    if (!ok) {
                        std::lock_guard lock(report);
                        std::cout << "client " << t << ": response " << r.id << " wrong: " << r.message << "\n";
                        ++wrong;
                    }
                    if (it != sent.end()) sent.erase(it);
                    ++answered;
                }
            } catch (const std::exception& e) {
                std::lock_guard lock(report);
                std::cout << "client " << t << ": " << e.what() << "\n";
                ++wrong;
            }
        });
    }
    for (auto& t : threads) t.join();
    CHECK(wrong.load() == 0);
    CHECK(answered.load() == clients * per_client);
}

TEST_CASE("small jobs from many connections are batched into one launch", "[server]") {
    server_process s = server_process::start({"--max-queue-delay-us", "2000"});
    std::atomic<std::size_t> largest{0};
    std::vector<std::thread> threads;
    for (int t = 0; t < 32; ++t) {
        threads.emplace_back([&, t] {
            connection c = s.connect();
            for (int k = 0; k < 10; ++k) c.send(small_job_json(std::to_string(t * 100 + k), 64), io_timeout);
            for (int k = 0; k < 10; ++k) {
                const response r = c.receive(io_timeout);
                std::size_t seen = largest.load();
                while (r.stats.batch_size > seen && !largest.compare_exchange_weak(seen, r.stats.batch_size)) {
                }
            }
        });
    }
    for (auto& t : threads) t.join();
    std::cout << "largest batch: " << largest.load() << " jobs\n";
    CHECK(largest.load() > 1);
}

TEST_CASE("a full queue answers busy at once, and every request is answered", "[server]") {
    server_process s = server_process::start({"--max-queue", "1", "--max-batch", "1"});
    // Heavy to compute, quick to send: jobs arrive faster than they run.
    const job big = benchmark_job(200000, 64);
    const binary_message request = encode_binary_request("0", big);
    std::atomic<int> busy{0}, ok{0}, other{0};
    std::vector<std::thread> threads;
    for (int t = 0; t < 8; ++t) {
        threads.emplace_back([&] {
            connection c = s.connect();
            for (int k = 0; k < 3; ++k) c.send(request, io_timeout);
            for (int k = 0; k < 3; ++k) {
                const response r = c.receive(io_timeout);
                if (r.ok)
                    ++ok;
                else if (r.code == error_code::busy)
                    ++busy;
                else
                    ++other;
            }
        });
    }
    for (auto& t : threads) t.join();
    std::cout << "full queue: " << ok.load() << " ok, " << busy.load() << " busy\n";
    CHECK(busy.load() > 0);
    CHECK(ok.load() > 0);
    CHECK(other.load() == 0);
    CHECK(ok.load() + busy.load() == 24);
}

TEST_CASE("every size limit gives its error and the connection stays usable", "[server]") {
    server_process s = server_process::start(
        {"--max-message-bytes", "200000", "--max-vertices", "1000", "--max-lights", "4", "--max-in-flight", "2"});
    connection c = s.connect();
    auto expect_error = [&](error_code code, const std::string& field) {
        const response r = c.receive(io_timeout);
        INFO("message: " << r.message);
        CHECK_FALSE(r.ok);
        CHECK(r.code == code);
        CHECK(r.field == field);
    };
    auto expect_ok = [&] {
        c.send(small_job_json("\"after\""), io_timeout);
        const response r = c.receive(io_timeout);
        CHECK(r.ok);
        CHECK(r.id == "\"after\"");
    };

    SECTION("a JSON line over max message bytes") {
        c.send("{\"id\": 1, \"padding\": \"" + std::string(300000, 'x') + "\"}\n", io_timeout);
        expect_error(error_code::too_large, "");
        expect_ok();
    }
    SECTION("a binary frame declaring more than max message bytes, sent whole") {
        job j = make_job(base_seed, 20000);
        c.send(encode_binary_request("5", j), io_timeout);
        const response r = c.receive(io_timeout);
        CHECK(r.code == error_code::too_large);
        CHECK(r.id == "5");
        expect_ok();
    }
    SECTION("more vertices than max vertices") {
        c.send(encode_json_request("1", few_lights(make_job(base_seed, 1500))), io_timeout);
        expect_error(error_code::too_large, "mesh.positions");
        c.send(encode_binary_request("2", few_lights(make_job(base_seed, 1500))), io_timeout);
        expect_error(error_code::too_large, "mesh.positions");
        expect_ok();
    }
    SECTION("more lights than max lights") {
        job j = few_lights(make_job(base_seed, 10));
        j.scene.lights.resize(5, light::gl_default(1));
        c.send(encode_json_request("3", j), io_timeout);
        expect_error(error_code::too_large, "lights");
        expect_ok();
    }
    SECTION("more pipelined requests than max in flight: reading pauses, all are answered") {
        for (int k = 0; k < 20; ++k) c.send(small_job_json(std::to_string(k)), io_timeout);
        std::set<std::string> ids;
        for (int k = 0; k < 20; ++k) ids.insert(c.receive(io_timeout).id);
        CHECK(ids.size() == 20);
    }
}

TEST_CASE("the connection limit refuses extra connections with busy", "[server]") {
    server_process s = server_process::start({"--max-connections", "3"});
    std::vector<connection> open;
    for (int k = 0; k < 3; ++k) {
        open.push_back(s.connect());
        open.back().send(encode_simple_request("1", op_kind::health), io_timeout);
        CHECK(open.back().receive(io_timeout).ok);
    }
    connection extra = s.connect();
    const response r = extra.receive(io_timeout);
    CHECK(r.code == error_code::busy);
    CHECK(r.retry_after_ms >= 1);  // when to retry (nothing queued: the floor of server/retry_hint.hpp)
    CHECK(extra.closed_by_peer(5s));
    open.pop_back();  // a slot frees
    std::this_thread::sleep_for(200ms);
    connection again = s.connect();
    again.send(encode_simple_request("2", op_kind::health), io_timeout);
    CHECK(again.receive(io_timeout).ok);
}

TEST_CASE("read and idle timeouts close connections that hold resources", "[server]") {
    server_process s = server_process::start({"--read-timeout", "1", "--idle-timeout", "2"});
    SECTION("a message that trickles in is cut off by the read timeout") {
        connection c = s.connect();
        c.send("{\"id\": 1,", io_timeout);
        const auto start = std::chrono::steady_clock::now();
        CHECK(c.closed_by_peer(5s));
        CHECK(std::chrono::steady_clock::now() - start < 4s);
    }
    SECTION("a connection that says nothing is closed by the idle timeout") {
        connection c = s.connect();
        CHECK(c.closed_by_peer(6s));
    }
    SECTION("the server keeps serving others") {
        connection c = s.connect();
        c.send(small_job_json("9"), io_timeout);
        CHECK(c.receive(io_timeout).ok);
    }
}

TEST_CASE("the write timeout closes a connection whose client does not take its answers", "[server]") {
    server_process s = server_process::start({"--write-timeout", "1", "--verbose"});
    // 16 MB of float32 colors, more than loopback's socket buffers hold: the
    // answer's write stays pending while the client reads nothing.
    connection c = s.connect();
    send_job(c, make_job(base_seed + 500, 1 << 20), wire_encoding::binary, "1");
    const auto give_up = std::chrono::steady_clock::now() + 20s;
    while (s.log().find("write timeout") == std::string::npos && std::chrono::steady_clock::now() < give_up)
        std::this_thread::sleep_for(50ms);
    INFO(s.log());
    CHECK(s.log().find("write timeout") != std::string::npos);
    // The server keeps serving others.
    connection other = s.connect();
    other.send(small_job_json("2"), io_timeout);
    CHECK(other.receive(io_timeout).ok);
}

TEST_CASE("malformed and vanishing clients are answered or closed as documented", "[server]") {
    server_process s = server_process::start();
    connection bystander = s.connect();

    SECTION("malformed JSON: parse_error, and the connection stays usable") {
        connection c = s.connect();
        c.send("{\"id\": 3, \"op\": \n", io_timeout);
        const response r = c.receive(io_timeout);
        CHECK(r.code == error_code::parse_error);
        c.send(small_job_json("4"), io_timeout);
        CHECK(c.receive(io_timeout).ok);
    }
    SECTION("an invalid job names its field, the next job on the connection runs") {
        connection c = s.connect();
        c.send(
            "{\"id\":5,\"lights\":[{},{},{},{\"spot_cutoff\":95}],\"mesh\":{\"positions\":[0,0,0],\"normals\":[0,0,1]}}"
            "\n",
            io_timeout);
        const response r = c.receive(io_timeout);
        CHECK(r.id == "5");
        CHECK(r.code == error_code::invalid_argument);
        CHECK(r.field == "lights[3].spot_cutoff");
        c.send(small_job_json("6"), io_timeout);
        CHECK(c.receive(io_timeout).ok);
    }
    SECTION("a binary header of another version: parse_error, then the server closes") {
        connection c = s.connect();
        std::string frame = binary::encode_head({}, "{}");
        frame[4] = 9;
        c.send(frame, io_timeout);
        const response r = c.receive(io_timeout);
        CHECK(r.code == error_code::parse_error);
        CHECK(c.closed_by_peer(5s));
    }
    SECTION("a truncated binary frame from a client that vanishes") {
        connection c = s.connect();
        const job j = make_job(base_seed, 5000);
        const binary_message m = encode_binary_request("7", j);
        c.send(m.head, io_timeout);
        c.send(std::string_view(reinterpret_cast<const char*>(m.sections[0].data()), 1000), io_timeout);
        c.close();
    }
    SECTION("half a JSON line, then the client vanishes") {
        connection c = s.connect();
        c.send("{\"id\": 8, \"mesh\": {\"positions\": [0, 0,", io_timeout);
        c.close();
    }
    // Whatever happened on the other connection, this one is served.
    bystander.send(small_job_json("99", 500), io_timeout);
    const response r = bystander.receive(io_timeout);
    CHECK(r.ok);
    CHECK(r.id == "99");
}

TEST_CASE("SIGTERM: accepted jobs are answered, new ones get unavailable, exit status 0", "[server]") {
    server_process s = server_process::start();
    std::vector<connection> clients;
    std::vector<job> jobs;
    double sent = 0;
    for (int k = 0; k < 4; ++k) {
        clients.push_back(s.connect());
        jobs.push_back(make_job(base_seed + 300 + static_cast<std::uint64_t>(k), 200000));
        sent += static_cast<double>(send_job(clients.back(), jobs.back(),
                                             k % 2 ? wire_encoding::binary : wire_encoding::json, std::to_string(k)));
    }
    connection late = s.connect();
    const std::string health = encode_simple_request("0", op_kind::health);
    const std::string stats = encode_simple_request("0", op_kind::stats);
    late.send(health, io_timeout);
    REQUIRE(late.receive(io_timeout).ok);
    sent += static_cast<double>(health.size());
    // Wait until the server has read every byte of the four jobs (a job counts
    // as accepted once read whole; one still arriving when the signal comes
    // gets `unavailable`, as docs/PROTOCOL.md says), and handed them on.
    for (int polls = 1;; ++polls) {
        late.send(stats, io_timeout);
        sent += static_cast<double>(stats.size());
        const response st = late.receive(io_timeout);
        REQUIRE(std::holds_alternative<stats_snapshot>(st.body));
        double seen = 0, received = 0;
        for (const auto& [name, value] : std::get<stats_snapshot>(st.body).values) {
            if (name == "requests_ok" || name == "requests_failed" || name == "requests_in_flight") seen += value;
            if (name == "bytes_in") received = value;
        }
        if (seen - 1 - polls >= 4 && received >= sent) break;
        REQUIRE(polls < 3000);
        std::this_thread::sleep_for(10ms);
    }
    std::this_thread::sleep_for(20ms);  // from the last byte read to the job's dispatch: microseconds
    s.signal(SIGTERM);
    std::this_thread::sleep_for(100ms);
    late.send(small_job_json("\"late\""), io_timeout);
    for (int k = 0; k < 4; ++k) {
        const response r = clients[k].receive(io_timeout);
        CHECK(r.id == std::to_string(k));
        const color_difference d = check(jobs[k], r);
        CHECK(d.within(color_tolerance));
    }
    // Not computed, and none will be there: the refusal carries the notice (a client that knows
    // it sends the job elsewhere).
    const response r = late.receive(io_timeout);
    CHECK(r.id == "\"late\"");
    CHECK_FALSE(r.ok);
    CHECK(r.code == error_code::unavailable);
    CHECK(r.notice == "draining");
    CHECK(late.draining());
    // The others' connections: the notice (before or after their answer), read past, then the close.
    for (auto& c : clients) {
        CHECK_THROWS(c.receive(io_timeout));
        CHECK(c.draining());
    }
    CHECK(s.wait(60s) == 0);
}

TEST_CASE("SIGTERM: every open connection is told the server is draining", "[server]") {
    server_process s = server_process::start();
    connection idle = s.connect();
    connection raw = s.connect();
    for (connection* c : {&idle, &raw}) {  // each one's session is up
        c->send(encode_simple_request("0", op_kind::health), io_timeout);
        REQUIRE(c->receive(io_timeout).ok);
        CHECK_FALSE(c->draining());
    }
    s.signal(SIGTERM);
    // The notice as it is on the wire: a JSON line of id null, unavailable, "notice":"draining".
    std::string seen;
    CHECK(raw.wait_closed(io_timeout, &seen));
    INFO("the connection got: " << seen);
    const auto nl = seen.find('\n');
    REQUIRE(nl != std::string::npos);
    const response notice = decode_json_response(seen.substr(0, nl));
    CHECK(notice.id == "null");
    CHECK_FALSE(notice.ok);
    CHECK(notice.code == error_code::unavailable);
    CHECK(notice.notice == "draining");
    CHECK(seen.substr(nl + 1).empty());  // nothing else: it had nothing in flight
    // A client's connection reads past it, says so, and then sees the close.
    CHECK_THROWS(idle.receive(io_timeout));
    CHECK(idle.draining());
    CHECK(s.wait(60s) == 0);
}

TEST_CASE("health, info, stats, and the metrics endpoint", "[server]") {
    server_process s = server_process::start({"--metrics-listen", "127.0.0.1:0"});
    connection c = s.connect();
    c.send(encode_simple_request("1", op_kind::health), io_timeout);
    const response h = c.receive(io_timeout);
    REQUIRE(std::holds_alternative<health_status>(h.body));
    CHECK(std::get<health_status>(h.body).ready);

    c.send(encode_simple_request("2", op_kind::info), io_timeout);
    const response i = c.receive(io_timeout);
    REQUIRE(std::holds_alternative<server_info>(i.body));
    const server_info& info = std::get<server_info>(i.body);
    CHECK(!info.devices.empty());
    CHECK(info.device == "opencl");
    bool has_limit = false;
    for (const auto& [name, value] : info.limits) has_limit |= name == "max_message_bytes" && value > 0;
    CHECK(has_limit);

    c.send(small_job_json("3"), io_timeout);
    CHECK(c.receive(io_timeout).ok);
    c.send(encode_simple_request("4", op_kind::stats), io_timeout);
    const response st = c.receive(io_timeout);
    REQUIRE(std::holds_alternative<stats_snapshot>(st.body));
    double jobs = -1;
    for (const auto& [name, value] : std::get<stats_snapshot>(st.body).values) {
        if (name == "jobs") jobs = value;
    }
    CHECK(jobs >= 1);

    // The metrics port is in the log: "metrics on http://127.0.0.1:PORT/metrics".
    const std::string log = s.log();
    const auto at = log.find("metrics on http://");
    REQUIRE(at != std::string::npos);
    const auto colon = log.find(':', at + 18);
    const auto address = client::server_address::parse(log.substr(at + 18, log.find('/', colon) - at - 18));
    auto http_get = [&](const std::string& path) {
        connection m = connection::open(address, 10s);
        m.send("GET " + path + " HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n", io_timeout);
        std::string text;
        char buf[4096];
        for (;;) {
            const ssize_t n = ::recv(m.native_handle(), buf, sizeof buf, 0);
            if (n > 0)
                text.append(buf, static_cast<std::size_t>(n));
            else if (n == 0)
                break;
            else
                std::this_thread::sleep_for(5ms);
        }
        return text;
    };
    const std::string metrics = http_get("/metrics");
    CHECK(metrics.find("HTTP/1.1 200") == 0);
    CHECK(metrics.find("fflight_requests_total{op=\"light\",outcome=\"ok\"} 1") != std::string::npos);
    CHECK(metrics.find("fflight_queue_seconds_bucket") != std::string::npos);
    CHECK(http_get("/readyz").find("HTTP/1.1 200") == 0);
    CHECK(http_get("/healthz").find("HTTP/1.1 200") == 0);
    CHECK(http_get("/nowhere").find("HTTP/1.1 404") == 0);
}

namespace {

// A token file that exists for the test's lifetime.
struct token_file {
    std::string path;
    explicit token_file(const std::string& token, const char* mode = "w") {
        char name[] = "/tmp/fflight_token_XXXXXX";
        const int fd = ::mkstemp(name);
        REQUIRE(fd >= 0);
        ::close(fd);
        path = name;
        std::FILE* f = std::fopen(path.c_str(), mode);
        REQUIRE(f);
        std::fputs(token.c_str(), f);
        std::fclose(f);
    }
    ~token_file() { std::remove(path.c_str()); }
};

}  // namespace

TEST_CASE("--token-file: requests without the token are refused before any work", "[server][security]") {
    const std::string secret = "s3cret-token-0123456789abcdef";
    token_file file(secret + "\n");
    server_process s = server_process::start({"--token-file", file.path});
    connection c = s.connect();
    const job j = few_lights(make_job(base_seed + 700, 1000));

    for (wire_encoding enc : {wire_encoding::json, wire_encoding::binary}) {
        INFO((enc == wire_encoding::json ? "json" : "binary"));
        for (const std::string& given :
             {std::string(), std::string("wrong"), secret + "x", secret.substr(0, 28) + "g"}) {
            INFO("token '" << given << "'");
            if (enc == wire_encoding::json)
                c.send(encode_json_request("1", j, given), io_timeout);
            else
                c.send(encode_binary_request("1", j, given), io_timeout);
            const response r = c.receive(io_timeout);
            CHECK_FALSE(r.ok);
            CHECK(r.code == error_code::unauthorized);
            CHECK(r.field == "token");
            CHECK(r.id == "1");
        }
        // The same connection, with the token: lit correctly.
        if (enc == wire_encoding::json)
            c.send(encode_json_request("2", j, secret), io_timeout);
        else
            c.send(encode_binary_request("2", j, secret), io_timeout);
        const response r = c.receive(io_timeout);
        CHECK(r.id == "2");
        CHECK(check(j, r).within(color_tolerance));
    }
    // health needs no token (load balancers probe it); info and stats do.
    c.send(encode_simple_request("3", op_kind::health), io_timeout);
    CHECK(c.receive(io_timeout).ok);
    for (op_kind op : {op_kind::info, op_kind::stats}) {
        c.send(encode_simple_request("4", op), io_timeout);
        const response r = c.receive(io_timeout);
        CHECK_FALSE(r.ok);
        CHECK(r.code == error_code::unauthorized);
        c.send(encode_simple_request("5", op, secret), io_timeout);
        CHECK(c.receive(io_timeout).ok);
    }
    // A token of the wrong type is a field error too.
    c.send("{\"id\":6,\"op\":\"info\",\"token\":42}\n", io_timeout);
    const response typed = c.receive(io_timeout);
    CHECK_FALSE(typed.ok);
    CHECK(typed.field == "token");
}

TEST_CASE("--token-file refuses unusable files with a clear message", "[server][security]") {
    auto refused = [](const std::vector<std::string>& args, const std::string& expect) {
        INFO(expect);
        bool threw = false;
        try {
            server_process s = server_process::start(args, 20s);
        } catch (const std::exception& e) {
            threw = true;
            CHECK_THAT(e.what(), Catch::Matchers::Contains(expect));
        }
        CHECK(threw);
    };
    token_file shorty("short\n");
    refused({"--token-file", shorty.path}, "16 to 1024 characters");
    token_file spaced("a token with spaces in it\n");
    refused({"--token-file", spaced.path}, "printable ASCII");
    token_file empty("");
    refused({"--token-file", empty.path}, "empty");
    refused({"--token-file", "/nonexistent/fflight/token"}, "cannot be read");
}

namespace {

// A binary frame as one string: head then sections.
std::string frame_bytes(const binary_message& m) {
    std::string all = m.head;
    for (const auto& s : m.sections) all.append(reinterpret_cast<const char*>(s.data()), s.size());
    return all;
}

}  // namespace

TEST_CASE("--max-receive-bytes: past the budget a message is answered busy and skipped; nothing else is lost",
          "[server][limits]") {
    server_process s = server_process::start({"--max-message-bytes", "1M", "--max-receive-bytes", "1M"});
    const job big = few_lights(make_job(base_seed + 800, 30000));  // 720 kB of binary sections
    const std::string binary_big = frame_bytes(encode_binary_request("\"big\"", big));
    const std::string json_big = encode_json_request("\"big-json\"", few_lights(make_job(base_seed + 801, 9000)));
    REQUIRE(json_big.size() > 600000);
    REQUIRE(json_big.size() < 1000000);

    // The server's bytes_in, which counts this connection's own stats requests too.
    connection watcher = s.connect();
    const std::string stats = encode_simple_request("\"s\"", op_kind::stats);
    auto bytes_in = [&] {
        watcher.send(stats, io_timeout);
        const response st = watcher.receive(io_timeout);
        REQUIRE(std::holds_alternative<stats_snapshot>(st.body));
        for (const auto& [name, value] : std::get<stats_snapshot>(st.body).values) {
            if (name == "bytes_in") return value;
        }
        FAIL("no bytes_in in stats");
        return 0.0;
    };

    for (const std::string* holder_message : {&binary_big, &json_big}) {
        INFO((holder_message == &binary_big ? "binary holds the budget" : "JSON holds the budget"));
        // A holds most of the budget: half its message sent, the rest withheld.
        connection a = s.connect();
        const std::size_t half = holder_message->size() / 2 + 100000;
        const double before = bytes_in();
        a.send(std::string_view(*holder_message).substr(0, half), io_timeout);
        // Until the server has read that half (and so reserved A's share):
        // a fixed sleep was too short on a loaded machine.
        for (int polls = 1; bytes_in() < before + static_cast<double>(half + polls * stats.size()); ++polls) {
            REQUIRE(polls < 3000);
            std::this_thread::sleep_for(10ms);
        }

        // B's big messages do not fit: busy, with their ids; B's small job still runs.
        connection b = s.connect();
        b.send(binary_big, io_timeout);
        b.send(json_big, io_timeout);
        b.send(small_job_json("\"small\""), io_timeout);
        std::map<std::string, response> answers;
        for (int k = 0; k < 3; ++k) {
            response r = b.receive(io_timeout);
            answers[r.id] = std::move(r);
        }
        REQUIRE(answers.count("\"big\"") == 1);
        REQUIRE(answers.count("\"big-json\"") == 1);
        REQUIRE(answers.count("\"small\"") == 1);
        CHECK(answers["\"small\""].ok);
        for (const char* id : {"\"big\"", "\"big-json\""}) {
            INFO(id);
            CHECK_FALSE(answers[id].ok);
            CHECK(answers[id].code == error_code::busy);
            CHECK_THAT(answers[id].message, Catch::Matchers::Contains("--max-receive-bytes"));
            CHECK(answers[id].retry_after_ms >= 1);  // binary envelope and JSON alike
        }
        // A finishes: answered; then B's retry fits. A's share of the budget is given back once
        // its answer is written, which can be a moment after A has read it: B retries a busy
        // answer, as a client is told to, for up to 5 s.
        a.send(std::string_view(*holder_message).substr(half), io_timeout);
        const response ra = a.receive(io_timeout);
        INFO("A's answer: " << (ra.ok ? "ok" : to_string(ra.code)) << " " << ra.message);
        CHECK(ra.ok);
        response rb;
        int retries = 0;
        for (const auto give_up = std::chrono::steady_clock::now() + 5s;; ++retries) {
            b.send(binary_big, io_timeout);
            rb = b.receive(io_timeout);
            if (rb.ok || rb.code != error_code::busy || std::chrono::steady_clock::now() >= give_up) break;
            std::this_thread::sleep_for(20ms);
        }
        INFO("B's busy answers before its retry fitted: " << retries);
        CHECK(rb.id == "\"big\"");
        CHECK(check(big, rb).within(color_tolerance));
    }
}

TEST_CASE("--max-receive-bytes below --max-message-bytes is refused at start", "[server][limits]") {
    bool threw = false;
    try {
        server_process s = server_process::start({"--max-message-bytes", "2M", "--max-receive-bytes", "1M"}, 20s);
    } catch (const std::exception& e) {
        threw = true;
        CHECK_THAT(e.what(), Catch::Matchers::Contains("--max-receive-bytes"));
    }
    CHECK(threw);
}
