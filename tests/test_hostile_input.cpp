// The hostile-input battery, against a real fflightd on 127.0.0.1: every
// kind of bad input gets the answer docs/PROTOCOL.md documents (an error
// naming the field, or the connection closed), the server stays up, a good
// job sent afterwards is answered with the reference's colors, and its memory
// stays bounded (peak RSS printed and checked at the end). Clients that
// vanish mid-job are among its cases, on the battery's server, so that its
// peak covers them too; then thousands of idle connections, on a server of
// their own. The faults at start and under load are in test_hostile_faults.cpp.
//
// What tests/test_server.cpp already covers (the size limits with small
// values, the connection limit, a binary header of another version, plain
// read and idle timeouts, a quiet SIGTERM) is not repeated here.
//
// The same battery runs over TLS as test_hostile_tls (this file compiled
// with FFLIGHT_HOSTILE_OVER_TLS, beside test_hostile_tls.cpp's handshake
// cases): its server serves TLS, every connection the cases open is a TLS
// one (the default client context trusts the test CA), and what is sent
// and awaited goes through TLS; the thousands of idle connections (the
// connection limit, not input) are left to the plaintext run.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <future>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <thread>

#include "fflight/benchmark_scene.hpp"
#include "test_hostile_support.hpp"
#ifdef FFLIGHT_HOSTILE_OVER_TLS
#include "tls_test_support.hpp"
#endif

using namespace fflight;
using namespace fflight::test;
using namespace fflight::hostile_test;
using namespace std::chrono_literals;

namespace {

// The battery's server: short read and idle timeouts so the slow-client
// cases finish in seconds.
constexpr int read_timeout_s = 2, idle_timeout_s = 3;
#ifdef FFLIGHT_HOSTILE_OVER_TLS
constexpr int handshake_timeout_s = 3;
#endif
// What the battery's server may reach at its peak. It starts at about
// 100 MiB (PoCL, the kernels); the battery declares 2 GB and more, sends
// 100,000-deep nesting, thousands of connections: none of that may show.
constexpr std::size_t peak_rss_bound_mib = 512;

// ---- the server and its process ----------------------------------------

// The battery's server lights with its generic kernels only
// (FFLIGHT_SPECIALIZE=0): the good jobs' scenes would otherwise start kernel
// builds in the background, whose memory (LLVM's) lands in the RSS
// measurements meant for the hostile input alone.
server_process start_battery_server() {
    std::vector<std::string> args = {"--read-timeout", std::to_string(read_timeout_s), "--idle-timeout",
                                     std::to_string(idle_timeout_s)};
#ifdef FFLIGHT_HOSTILE_OVER_TLS
    // Server certificates only: a client certificate adds nothing to what the input does.
    args.insert(args.end(), {"--tls-cert", cert("server.pem"), "--tls-key", cert("server.key"),
                             "--tls-handshake-timeout", std::to_string(handshake_timeout_s)});
    client::set_default_tls(client_tls("ca"));  // what server_process::connect opens
#endif
    ::setenv("FFLIGHT_SPECIALIZE", "0", 1);
    server_process s = server_process::start(args);
    ::unsetenv("FFLIGHT_SPECIALIZE");
    return s;
}

}  // namespace

server_process& hostile_battery_server() {
    static server_process s = start_battery_server();
    return s;
}

namespace {

server_process& battery_server() { return hostile_battery_server(); }

// A /proc/PID/status value in kB (VmRSS, VmHWM).
std::size_t status_kib(pid_t pid, const std::string& key) {
    std::ifstream f("/proc/" + std::to_string(pid) + "/status");
    std::string line;
    while (std::getline(f, line)) {
        if (line.rfind(key + ":", 0) == 0) return std::stoull(line.substr(key.size() + 1));
    }
    return 0;
}

// Raises this process's soft descriptor limit to the hard one (servers
// started afterwards inherit it); returns the soft limit now in force.
rlim_t raise_fd_limit() {
    rlimit r{};
    ::getrlimit(RLIMIT_NOFILE, &r);
    if (r.rlim_cur < r.rlim_max) {
        r.rlim_cur = r.rlim_max;
        ::setrlimit(RLIMIT_NOFILE, &r);
        ::getrlimit(RLIMIT_NOFILE, &r);
    }
    return r.rlim_cur;
}

// The next answer on `c` is the error `code` naming `field`, for request `id`.
void expect_error(connection& c, error_code code, const std::string& field, const std::string& id,
                  const std::string& message_has = "") {
    const response r = c.receive(io_timeout);
    INFO("answer: " << describe(r));
    CHECK_FALSE(r.ok);
    CHECK(r.code == code);
    CHECK(r.field == field);
    CHECK(r.id == id);
    CHECK_FALSE(r.message.empty());
    if (!message_has.empty()) CHECK(r.message.find(message_has) != std::string::npos);
}

struct json_case {
    std::string line;  // without '\n'
    error_code code;
    std::string field;
    std::string id;
    std::string message_has;
};

// Every case on one connection, each answered in turn; then a good job on it.
void run_json_cases(const std::vector<json_case>& cases) {
    server_process& s = battery_server();
    connection c = s.connect();
    for (const json_case& k : cases) {
        INFO("request: " << (k.line.size() > 200 ? k.line.substr(0, 200) + "..." : k.line));
        c.send(k.line + "\n", io_timeout);
        expect_error(c, k.code, k.field, k.id, k.message_has);
    }
    good_job(c);
    CHECK(alive(s.pid()));
}

std::map<std::string, double> stats_of(connection& c) {
    c.send(encode_simple_request("\"stats\"", op_kind::stats), io_timeout);
    const response r = c.receive(io_timeout);
    REQUIRE(std::holds_alternative<stats_snapshot>(r.body));
    std::map<std::string, double> out;
    for (const auto& [name, value] : std::get<stats_snapshot>(r.body).values) out[name] = value;
    return out;
}

// Polls `stats` on `c` until `done` holds (true) or `timeout` passes (false).
template <class Predicate>
bool stats_until(connection& c, std::chrono::milliseconds timeout, Predicate done,
                 std::map<std::string, double>* last = nullptr) {
    const auto deadline = clock_type::now() + timeout;
    for (;;) {
        const auto st = stats_of(c);
        if (last) *last = st;
        if (done(st)) return true;
        if (clock_type::now() >= deadline) return false;
        std::this_thread::sleep_for(50ms);
    }
}

// ---- raw bytes ------------------------------------------------------------

std::string le(std::uint64_t v, int bytes) {
    std::string s;
    for (int i = 0; i < bytes; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
    return s;
}

// A frame header with any values, valid or not.
std::string raw_header(std::uint16_t version, std::uint16_t sections, std::uint32_t envelope_bytes,
                       std::uint32_t flags = 0) {
    return "FFLB" + le(version, 2) + le(sections, 2) + le(envelope_bytes, 4) + le(flags, 4);
}

std::string floats(std::initializer_list<float> values) {
    std::string s(values.size() * 4, '\0');
    std::memcpy(s.data(), values.begin(), s.size());
    return s;
}

// Sends `text` (cyclically) one byte a second until the server closes the
// connection; the seconds that took, or -1 when it kept it open for `limit`.
double trickle(const server_process& s, std::string_view text, std::chrono::seconds limit) {
    connection c = s.connect();
    const auto start = clock_type::now();
    auto elapsed = [&] { return std::chrono::duration<double>(clock_type::now() - start).count(); };
    for (std::size_t i = 0; clock_type::now() - start < limit; ++i) {
        const char b = text[i % text.size()];
        try {
            c.send(std::string_view(&b, 1), 1s);  // over TLS, a record a byte
        } catch (const std::exception&) {
            return elapsed();
        }
        if (c.wait_closed(1s)) return elapsed();
    }
    return -1;
}

// How many answers the server owes for `bytes` read as JSON lines: it skips
// whitespace between messages and answers every line that has something.
std::size_t lines_with_content(const std::string& bytes) {
    std::size_t pos = 0, n = 0;
    while (pos < bytes.size()) {
        while (pos < bytes.size() &&
               (bytes[pos] == ' ' || bytes[pos] == '\n' || bytes[pos] == '\r' || bytes[pos] == '\t')) {
            ++pos;
        }
        if (pos == bytes.size()) break;
        ++n;
        const auto nl = bytes.find('\n', pos);
        if (nl == std::string::npos) break;
        pos = nl + 1;
    }
    return n;
}

std::string random_bytes(std::mt19937_64& rng, std::size_t n) {
    std::string s(n, '\0');
    for (auto& c : s) c = static_cast<char>(rng() & 0xff);
    return s;
}

}  // namespace

// ===========================================================================
// The battery: one server takes every hostile input in turn.
// ===========================================================================

TEST_CASE("malformed JSON is parse_error with a null id; the connection stays usable", "[hostile]") {
    run_json_cases({
        {R"({"id":1,)", error_code::parse_error, "", "null", "invalid JSON"},
        {R"({"id":1 "op":"health"})", error_code::parse_error, "", "null", "invalid JSON"},
        {R"({"id":1,"op":"health",})", error_code::parse_error, "", "null", "invalid JSON"},
        {R"({'id':1})", error_code::parse_error, "", "null", "invalid JSON"},
        {R"([1,2)", error_code::parse_error, "", "null", "invalid JSON"},
        {R"(})", error_code::parse_error, "", "null", "invalid JSON"},
        {R"({"id":1}{"id":2})", error_code::parse_error, "", "null", "invalid JSON"},
        {R"({"id":0x10})", error_code::parse_error, "", "null", "invalid JSON"},
        {R"({"id":123456789012345678901234567890})", error_code::parse_error, "", "null", "64 bits"},
        {"\"just a string\"", error_code::invalid_argument, "", "null", "JSON object"},
        {"[1,2,3]", error_code::invalid_argument, "", "null", "JSON object"},
    });
}

TEST_CASE("wrong types are invalid_argument naming the field", "[hostile]") {
    run_json_cases({
        {R"({"id":20,"lights":{},)" + M + "}", error_code::invalid_argument, "lights", "20", "expected an array"},
        {R"({"id":21,"normalize":"yes",)" + M + "}", error_code::invalid_argument, "normalize", "21", "true or false"},
        {R"({"id":22,"material":{"front":{"shininess":"high"}},)" + M + "}", error_code::invalid_argument,
         "material.front.shininess", "22", "expected a number, got a string"},
        {R"({"id":23,"mesh":{"positions":"0,0,0","normals":[0,0,1]}})", error_code::invalid_argument, "mesh.positions",
         "23", "expected an array"},
        {R"({"id":24,"mesh":{"positions":[0,"0",0],"normals":[0,0,1]}})", error_code::invalid_argument,
         "mesh.positions[1]", "24", "a number"},
        {R"({"id":25,"lights":[{"position":[0,0,1,true]}],)" + M + "}", error_code::invalid_argument,
         "lights[0].position[3]", "25", "a number"},
        {R"({"id":26,"op":7})", error_code::invalid_argument, "op", "26", "a string"},
        {R"({"id":[1],"op":"health"})", error_code::invalid_argument, "id", "null", "a string or a number"},
        {R"({"id":{"a":1},"op":"health"})", error_code::invalid_argument, "id", "null", "a string or a number"},
        {R"({"id":27,"mesh":[]})", error_code::invalid_argument, "mesh", "27", "an object"},
        {R"({"id":28,"output":{"format":"rgb"},)" + M + "}", error_code::invalid_argument, "output.format", "28",
         "not one of"},
        {R"({"id":29,"lights":[null],)" + M + "}", error_code::invalid_argument, "lights[0]", "29", "an object"},
        {R"({"id":"s","light_model":{"two_side":1},)" + M + "}", error_code::invalid_argument, "light_model.two_side",
         "\"s\"", "true or false"},
    });
}

TEST_CASE("a missing mesh or array is invalid_argument naming it", "[hostile]") {
    run_json_cases({
        {R"({"id":30,"lights":[{}]})", error_code::invalid_argument, "mesh", "30", "required"},
        {R"({"id":31,"mesh":{"positions":[0,0,0]}})", error_code::invalid_argument, "mesh.normals", "31", "required"},
        {R"({"id":32,"mesh":{"normals":[0,0,1]}})", error_code::invalid_argument, "mesh.positions", "32", "required"},
        {R"({"id":33,"mesh":null})", error_code::invalid_argument, "mesh", "33", "null"},
        {R"({"id":34,"color_material":{},)" + M + "}", error_code::invalid_argument, "mesh.colors", "34", "required"},
        {R"({"id":35})", error_code::invalid_argument, "mesh", "35", "required"},
    });
    // Binary: a frame without its normals section, and one with a mesh in
    // its envelope; both are well-formed frames, so the connection stays.
    server_process& s = battery_server();
    connection c = s.connect();
    c.send(binary::encode_head({sec(binary::section_kind::positions, 12)}, R"({"id":36})") + floats({0, 0, 0}),
           io_timeout);
    expect_error(c, error_code::invalid_argument, "mesh.normals", "36", "required");
    c.send(binary::encode_head({sec(binary::section_kind::positions, 12), sec(binary::section_kind::normals, 12)},
                               R"({"id":37,)" + M + "}") +
               floats({0, 0, 0}) + floats({0, 0, 1}),
           io_timeout);
    expect_error(c, error_code::invalid_argument, "mesh", "37", "sections");
    good_job(c);
}

TEST_CASE("arrays of the wrong length are invalid_argument naming the array", "[hostile]") {
    run_json_cases({
        {R"({"id":40,"mesh":{"positions":[0,0,0,1],"normals":[0,0,1,0]}})", error_code::invalid_argument,
         "mesh.positions", "40", "not 3 per vertex"},
        {R"({"id":41,"mesh":{"positions":[0,0,0],"normals":[0,0,1,0,0,1]}})", error_code::invalid_argument,
         "mesh.normals", "41", "expected 3"},
        {R"({"id":42,"lights":[{"position":[0,0,1]}],)" + M + "}", error_code::invalid_argument, "lights[0].position",
         "42", "expected 4 numbers, got 3"},
        {R"({"id":43,"modelview":[1,0,0,0,0,1,0,0,0,0,1,0,0,0,0],)" + M + "}", error_code::invalid_argument,
         "modelview", "43", "expected 16 numbers"},
        {R"({"id":44,"lights":[{},{"spot_direction":[0,0,-1,0]}],)" + M + "}", error_code::invalid_argument,
         "lights[1].spot_direction", "44", "expected 3 numbers, got 4"},
        {R"({"id":45,"color_material":{},"mesh":{"positions":[0,0,0],"normals":[0,0,1],"colors":[1,1,1]}})",
         error_code::invalid_argument, "mesh.colors", "45", "expected 4"},
        {R"({"id":46,"light_model":{"ambient":[]},)" + M + "}", error_code::invalid_argument, "light_model.ambient",
         "46", "got 0"},
        {R"({"id":47,"lights":[{"attenuation":[1,0,0,0,0,0,0,0]}],)" + M + "}", error_code::invalid_argument,
         "lights[0].attenuation", "47", "got 8"},
    });
    // Binary section sizes that do not agree: answered, payload skipped, the
    // connection stays usable.
    server_process& s = battery_server();
    connection c = s.connect();
    c.send(binary::encode_head({sec(binary::section_kind::positions, 12), sec(binary::section_kind::normals, 24)},
                               R"({"id":48})") +
               floats({0, 0, 0}) + floats({0, 0, 1, 0, 0, 1}),
           io_timeout);
    expect_error(c, error_code::invalid_argument, "mesh.normals", "48", "24 bytes");
    c.send(binary::encode_head({sec(binary::section_kind::positions, 13), sec(binary::section_kind::normals, 13)},
                               R"({"id":49})") +
               std::string(26, '\0'),
           io_timeout);
    expect_error(c, error_code::invalid_argument, "mesh.positions", "49", "not 12 per vertex");
    good_job(c);
}

TEST_CASE("NaN, Infinity and 1e39: not JSON, or beyond float32, each named", "[hostile]") {
    run_json_cases({
        {R"({"id":50,"material":{"front":{"shininess":NaN}},)" + M + "}", error_code::parse_error, "", "null",
         "invalid JSON"},
        {R"({"id":51,"mesh":{"positions":[0,Infinity,0],"normals":[0,0,1]}})", error_code::parse_error, "", "null",
         "invalid JSON"},
        {R"({"id":52,"mesh":{"positions":[0,-Infinity,0],"normals":[0,0,1]}})", error_code::parse_error, "", "null",
         "invalid JSON"},
        {R"({"id":53,"mesh":{"positions":[0,0,0],"normals":[nan,0,1]}})", error_code::parse_error, "", "null",
         "invalid JSON"},
        {R"({"id":54,"mesh":{"positions":[0,1e39,0],"normals":[0,0,1]}})", error_code::invalid_argument,
         "mesh.positions[1]", "54", "beyond float32's finite range"},
        {R"({"id":55,"lights":[{"ambient":[0,0,-1e39,1]}],)" + M + "}", error_code::invalid_argument,
         "lights[0].ambient[2]", "55", "beyond float32's finite range"},
        {R"({"id":56,"modelview":[1e39,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1],)" + M + "}", error_code::invalid_argument,
         "modelview[0]", "56", "beyond float32's finite range"},
        {R"({"id":57,"material":{"front":{"shininess":1e400}},)" + M + "}", error_code::parse_error, "", "null",
         "beyond double's range"},
        {R"({"id":58,"mesh":{"positions":[0,0,0],"normals":[0,0,3.5e38]}})", error_code::invalid_argument,
         "mesh.normals[2]", "58", "beyond float32's finite range"},
    });
    // Binary frames carry NaN and infinities for real: refused where they stand.
    server_process& s = battery_server();
    connection c = s.connect();
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
    const std::vector<binary::section> two = {sec(binary::section_kind::positions, 24),
                                              sec(binary::section_kind::normals, 24)};
    c.send(binary::encode_head(two, R"({"id":59})") + floats({0, 0, 0, 1, 1, 1}) + floats({0, 0, 1, 0, nan, 1}),
           io_timeout);
    expect_error(c, error_code::invalid_argument, "mesh.normals[4]", "59", "NaN");
    c.send(binary::encode_head(two, R"({"id":60})") + floats({0, 0, 0, -inf, 1, 1}) + floats({0, 0, 1, 0, 0, 1}),
           io_timeout);
    expect_error(c, error_code::invalid_argument, "mesh.positions[3]", "60", "finite");
    good_job(c);
}

TEST_CASE("unknown fields are invalid_argument naming their path", "[hostile]") {
    run_json_cases({
        {R"({"id":61,"colour":[1,0,0,1],)" + M + "}", error_code::invalid_argument, "colour", "61", "unknown field"},
        {R"({"id":62,"lights":[{"postion":[0,0,1,0]}],)" + M + "}", error_code::invalid_argument, "lights[0].postion",
         "62", "unknown field"},
        {R"({"id":63,"mesh":{"positions":[0,0,0],"normals":[0,0,1],"uvs":[0,0]}})", error_code::invalid_argument,
         "mesh.uvs", "63", "unknown field"},
        {R"({"id":64,"material":{"front":{"glow":1}},)" + M + "}", error_code::invalid_argument, "material.front.glow",
         "64", "unknown field"},
        {R"({"id":65,"material":{"side":{}},)" + M + "}", error_code::invalid_argument, "material.side", "65",
         "unknown field"},
        {R"({"id":66,"output":{"gamma":2.2},)" + M + "}", error_code::invalid_argument, "output.gamma", "66",
         "unknown field"},
        {R"({"id":67,"op":"health","lights":[]})", error_code::invalid_argument, "lights", "67", "takes no job fields"},
        {R"({"id":68,"op":"explode"})", error_code::invalid_argument, "op", "68", "not one of"},
        {R"({"id":69,"":1,)" + M + "}", error_code::invalid_argument, "", "69", "unknown field"},
    });
    server_process& s = battery_server();
    connection c = s.connect();
    c.send(binary::encode_head({sec(binary::section_kind::positions, 12), sec(binary::section_kind::normals, 12)},
                               R"({"id":70,"light_model":{"local_viewer":true,"fog":1}})") +
               floats({0, 0, 0}) + floats({0, 0, 1}),
           io_timeout);
    expect_error(c, error_code::invalid_argument, "light_model.fog", "70", "unknown field");
    c.send(binary::encode_head({sec(binary::section_kind::positions, 12),
                                sec(binary::section_kind::normals, 12),
                                {static_cast<binary::section_kind>(9), binary::section_format::float32, 4}},
                               R"({"id":71})") +
               floats({0, 0, 0}) + floats({0, 0, 1}) + floats({1}),
           io_timeout);
    expect_error(c, error_code::invalid_argument, "sections", "71", "section kind 9");
    good_job(c);
}

TEST_CASE("100,000 levels of nesting are parse_error, in a line or an envelope", "[hostile]") {
    constexpr std::size_t depth = 100000;
    const std::string arrays =
        R"({"id":72,"lights":)" + std::string(depth, '[') + std::string(depth, ']') + "," + M + "}";
    std::string objects = R"({"id":73,"material":)";
    for (std::size_t i = 0; i < depth; ++i) objects += R"({"front":)";
    objects += "1" + std::string(depth, '}') + "," + M + "}";
    run_json_cases({
        {arrays, error_code::parse_error, "", "null", "deep"},
        {objects, error_code::parse_error, "", "null", "deep"},
        {std::string(depth, '['), error_code::parse_error, "", "null", ""},
    });
    server_process& s = battery_server();
    connection c = s.connect();
    const std::string envelope = R"({"id":74,"lights":)" + std::string(depth, '[') + std::string(depth, ']') + "}";
    c.send(binary::encode_head({sec(binary::section_kind::positions, 12), sec(binary::section_kind::normals, 12)},
                               envelope) +
               floats({0, 0, 0}) + floats({0, 0, 1}),
           io_timeout);
    expect_error(c, error_code::parse_error, "", "null", "deep");
    good_job(c);
}

TEST_CASE("a declared length of 2 GB is too_large at once, before any payload", "[hostile]") {
    server_process& s = battery_server();
    // Measured around the hostile requests alone (the good jobs may build
    // kernel variants, which takes memory of its own).
    const std::size_t rss_before = status_kib(s.pid(), "VmRSS");
    std::size_t rss_after = 0;
    constexpr std::uint64_t two_gb = 2147483640;  // 12 bytes a vertex
    SECTION("positions and normals of 2 GB each") {
        connection c = s.connect();
        c.send(binary::encode_head(
                   {sec(binary::section_kind::positions, two_gb), sec(binary::section_kind::normals, two_gb)},
                   R"({"id":80})"),
               io_timeout);
        // The answer comes without the payload: the client may stop sending.
        const response r = c.receive(5s);
        INFO("answer: " << describe(r));
        CHECK(r.code == error_code::too_large);
        CHECK(r.id == "80");
        CHECK(r.message.find("over the limit") != std::string::npos);
        // The payload it then skips never comes: the read timeout ends the connection.
        CHECK(c.wait_closed(std::chrono::seconds(read_timeout_s + 4)));
        rss_after = status_kib(s.pid(), "VmRSS");
    }
    SECTION("an envelope of 2 GB") {
        connection c = s.connect();
        c.send(raw_header(1, 0, 0x80000000u), io_timeout);
        const response r = c.receive(5s);
        INFO("answer: " << describe(r));
        CHECK(r.code == error_code::too_large);
        CHECK(r.id == "null");
        rss_after = status_kib(s.pid(), "VmRSS");
    }
    SECTION("sections whose sizes add up past 2^64") {
        connection c = s.connect();
        c.send(binary::encode_head({sec(binary::section_kind::positions, UINT64_MAX - 11),
                                    sec(binary::section_kind::normals, UINT64_MAX - 11)},
                                   R"({"id":82})"),
               io_timeout);
        const response r = c.receive(5s);
        INFO("answer: " << describe(r));
        CHECK(r.code == error_code::too_large);
        CHECK(r.id == "82");
        rss_after = status_kib(s.pid(), "VmRSS");
    }
#ifndef FFLIGHT_HOSTILE_OVER_TLS
    // Not over TLS: the 540 MB must come within the 2 s read timeout, which the
    // encryption at both ends makes a matter of the machine's speed (under
    // ASan, too slow); the skipping is the same code over either stream.
    SECTION("a refused frame whose payload does come: skipped, and the connection is reused") {
        // 540 MB, over the default 512 MiB limit, sent for real at loopback speed.
        connection c = s.connect();
        constexpr std::uint64_t bytes = 270000000;  // per section
        c.send(binary::encode_head(
                   {sec(binary::section_kind::positions, bytes), sec(binary::section_kind::normals, bytes)},
                   R"({"id":83})"),
               io_timeout);
        const response r = c.receive(5s);
        INFO("answer: " << describe(r));
        CHECK(r.code == error_code::too_large);
        CHECK(r.id == "83");
        const std::string chunk(8 << 20, '\0');
        for (std::uint64_t sent = 0; sent < 2 * bytes; sent += chunk.size()) {
            c.send(std::string_view(chunk).substr(
                       0, static_cast<std::size_t>(std::min<std::uint64_t>(chunk.size(), 2 * bytes - sent))),
                   io_timeout);
        }
        rss_after = status_kib(s.pid(), "VmRSS");
        std::cout << "a refused 540 MB frame, skipped: server RSS " << rss_before / 1024 << " MiB before, "
                  << rss_after / 1024 << " MiB after\n";
        good_job(c);
    }
#endif
    good_job_on_new_connection(s);
    INFO("RSS before " << rss_before / 1024 << " MiB, after " << rss_after / 1024 << " MiB");
    CHECK(rss_after < rss_before + 64 * 1024);  // nothing of the declared size was allocated
}

TEST_CASE("a job over the default limits is too_large naming the limited field", "[hostile]") {
    // tests/test_server.cpp checks each limit with small values; here the
    // defaults themselves hold (16M vertices, 4096 lights).
    server_process& s = battery_server();
    const std::size_t rss_before = status_kib(s.pid(), "VmRSS");
    {
        // 2^24 + 1 vertices: 402 MB of sections, under the message limit,
        // over the vertex limit; refused from the section table alone.
        connection c = s.connect();
        constexpr std::uint64_t bytes = 12 * ((std::uint64_t{1} << 24) + 1);
        c.send(binary::encode_head(
                   {sec(binary::section_kind::positions, bytes), sec(binary::section_kind::normals, bytes)},
                   R"({"id":84})"),
               io_timeout);
        expect_error(c, error_code::too_large, "mesh.positions", "84",
                     "16777217 vertices is over the limit of 16777216");
    }
    connection c = s.connect();
    std::string lights;
    for (int k = 0; k < 4097; ++k) lights += k ? ",{}" : "{}";
    c.send(R"({"id":85,"lights":[)" + lights + "]," + M + "}\n", io_timeout);
    expect_error(c, error_code::too_large, "lights", "85", "4097 lights is over the limit of 4096");
    // Measured before the good jobs (which may build kernel variants).
    const std::size_t rss_after = status_kib(s.pid(), "VmRSS");
    INFO("RSS before " << rss_before / 1024 << " MiB, after " << rss_after / 1024 << " MiB");
    CHECK(rss_after < rss_before + 64 * 1024);  // the 402 MB were never allocated
    good_job(c);
    good_job_on_new_connection(s);
}

TEST_CASE("truncated binary messages: the connection is closed, unanswered", "[hostile]") {
    server_process& s = battery_server();
    const job j = make_job(base_seed + 7, 5000);
    const binary_message m = encode_binary_request("90", j);
    const auto start = clock_type::now();
    // Cut short, the client still there: closed by the read timeout.
    connection header_only = s.connect();
    header_only.send(m.head.substr(0, 10), io_timeout);
    connection table_only = s.connect();
    table_only.send(m.head.substr(0, binary::header_bytes + 8), io_timeout);
    connection half_payload = s.connect();
    half_payload.send(m.head, io_timeout);
    half_payload.send(std::string_view(reinterpret_cast<const char*>(m.sections[0].data()), 1000), io_timeout);
    // Cut short by the end of the client's stream: closed at once.
    connection half_envelope = s.connect();
    half_envelope.send(m.head.substr(0, m.head.size() - 5), io_timeout);
    ::shutdown(half_envelope.native_handle(), SHUT_WR);

    std::string seen;
    CHECK(half_envelope.wait_closed(5s, &seen));
    CHECK(seen.empty());
    for (connection* c : {&header_only, &table_only, &half_payload}) {
        seen.clear();
        CHECK(c->wait_closed(std::chrono::seconds(read_timeout_s + 4), &seen));
        CHECK(seen.empty());
    }
    const double took = std::chrono::duration<double>(clock_type::now() - start).count();
    INFO("closed after " << took << " s");
    CHECK(took >= read_timeout_s - 0.5);
    CHECK(took < read_timeout_s + 4);

    // Headers that cannot be read: parse_error, then the server closes (the
    // stream cannot be resynchronized).
    // (More sections than a scene's largest: binary::max_sections.)
    const auto too_many = static_cast<std::uint16_t>(binary::max_sections + 1);
    for (const std::string& bad : {raw_header(1, too_many, 2), raw_header(1, 2, 2, 1), raw_header(0, 2, 2)}) {
        connection c = s.connect();
        c.send(bad + "{}", io_timeout);
        const response r = c.receive(io_timeout);
        INFO("answer: " << describe(r));
        CHECK(r.code == error_code::parse_error);
        CHECK(r.id == "null");
        CHECK(c.wait_closed(5s));
    }
    good_job_on_new_connection(s);
    CHECK(alive(s.pid()));
}

TEST_CASE("invalid UTF-8 is parse_error; valid UTF-8 is echoed verbatim", "[hostile]") {
    run_json_cases({
        {"{\"id\":91,\"op\":\"\xff\xfe\"}", error_code::parse_error, "", "null", "UTF-8"},
        {"{\"id\":92,\"\xc0\xaf\":1}", error_code::parse_error, "", "null", "UTF-8"},               // overlong '/'
        {"{\"id\":93,\"op\":\"\xed\xa0\x80\"}", error_code::parse_error, "", "null", "UTF-8"},      // a surrogate
        {"{\"id\":94,\"op\":\"\xe2\x82\"}", error_code::parse_error, "", "null", "UTF-8"},          // cut short
        {"{\"id\":95,\"op\":\"\xf4\x90\x80\x80\"}", error_code::parse_error, "", "null", "UTF-8"},  // past U+10FFFF
        {"{\"id\":96,\xf8\x88\x80\x80\x80}", error_code::parse_error, "", "null", "UTF-8"},         // outside a string
        {"{\"id\":97,\"\\ud800\":1}", error_code::parse_error, "", "null", "invalid JSON"},  // a lone escaped surrogate
        {"{\"id\":\"h\xc3\xa9llo \xe2\x9c\x93\",\"op\":\"explode\"}", error_code::invalid_argument, "op",
         "\"h\xc3\xa9llo \xe2\x9c\x93\"", "not one of"},
        {"{\"id\":98,\"\xe2\x9c\x93\":1,\"op\":\"health\"}", error_code::invalid_argument, "\xe2\x9c\x93", "98",
         "unknown field"},
    });
    server_process& s = battery_server();
    connection c = s.connect();
    c.send(binary::encode_head({sec(binary::section_kind::positions, 12), sec(binary::section_kind::normals, 12)},
                               "{\"id\":99,\"op\":\"\xff\"}") +
               floats({0, 0, 0}) + floats({0, 0, 1}),
           io_timeout);
    expect_error(c, error_code::parse_error, "", "null", "UTF-8");
    good_job(c);
}

TEST_CASE("random bytes: every line answered with an error, or the connection closed after a bad header", "[hostile]") {
    server_process& s = battery_server();
    std::mt19937_64 rng(base_seed + 11);
    SECTION("random lines") {
        std::string bytes;
        do {
            bytes = random_bytes(rng, 64 * 1024) + "\n";
        } while (bytes.find("FFLB") != std::string::npos);
        const std::size_t expected = lines_with_content(bytes);
        connection c = s.connect();
        std::thread sender([&] { c.send(bytes, io_timeout); });
        std::map<std::string, int> codes;
        for (std::size_t k = 0; k < expected; ++k) {
            const response r = c.receive(io_timeout);
            ++codes[r.ok ? "ok" : std::string(to_string(r.code))];
            CHECK(r.id == "null");
        }
        sender.join();
        std::cout << "random bytes: " << bytes.size() << " bytes, " << expected << " answers:";
        for (const auto& [code, n] : codes) std::cout << " " << code << " " << n;
        std::cout << "\n";
        CHECK(codes["parse_error"] + codes["invalid_argument"] == static_cast<int>(expected));
        good_job(c);
    }
    SECTION("random bytes after the binary magic") {
        for (int k = 0; k < 5; ++k) {
            connection c = s.connect();
            c.send("FFLB" + random_bytes(rng, 4096), io_timeout);
            const response r = c.receive(io_timeout);
            INFO("answer: " << describe(r));
            CHECK(r.code == error_code::parse_error);
            CHECK(c.wait_closed(5s));
        }
    }
    SECTION("a valid header, then random section table, envelope and payload") {
        // All at once, so that their read timeouts run together.
        std::vector<connection> conns;
        for (int k = 0; k < 20; ++k) {
            connection c = s.connect();
            const auto count = static_cast<std::uint16_t>(rng() % 9);
            const auto envelope = static_cast<std::uint32_t>(rng() % 64);
            c.send(raw_header(1, count, envelope) +
                       random_bytes(rng, count * binary::section_entry_bytes + envelope + 256),
                   io_timeout);
            conns.push_back(std::move(c));
        }
        // A random table is refused (kind, format or sizes): answered, or
        // its payload is awaited until the read timeout closes the connection.
        for (std::size_t k = 0; k < conns.size(); ++k) {
            std::string seen;
            const bool closed = conns[k].wait_closed(std::chrono::seconds(read_timeout_s + 6), &seen);
            INFO("connection " << k << ": answer bytes: " << seen.size());
            CHECK(closed);
        }
    }
    good_job_on_new_connection(s);
    CHECK(alive(s.pid()));
}

TEST_CASE("a client sending a byte a second is cut off by the timeouts while others are served", "[hostile]") {
    server_process& s = battery_server();
    const std::string message = R"({"id":100,"lights":[{}],)" + M + "}\n";
    std::future<double> in_json = std::async(std::launch::async, [&] { return trickle(s, message, 12s); });
    std::future<double> in_frame = std::async(std::launch::async, [&] {
        return trickle(s, binary::encode_head({sec(binary::section_kind::positions, 12)}, "{}"), 12s);
    });
    // Whitespace between messages is not a request: it does not keep the
    // connection from its idle timeout.
    std::future<double> in_whitespace = std::async(std::launch::async, [&] { return trickle(s, " ", 12s); });
    connection other = s.connect();
    int served = 0;
    while (in_whitespace.wait_for(250ms) != std::future_status::ready) {
        good_job(other);
        ++served;
    }
    const double json_s = in_json.get(), frame_s = in_frame.get(), whitespace_s = in_whitespace.get();
    std::cout << "byte a second: closed after " << json_s << " s (JSON line), " << frame_s << " s (binary frame), "
              << whitespace_s << " s (whitespace); " << served << " good jobs served meanwhile\n";
    CHECK(json_s >= read_timeout_s - 0.5);
    CHECK(json_s < read_timeout_s + 3);
    CHECK(frame_s >= read_timeout_s - 0.5);
    CHECK(frame_s < read_timeout_s + 3);
    CHECK(whitespace_s >= idle_timeout_s - 0.5);
    CHECK(whitespace_s < idle_timeout_s + 3);
    CHECK(served > 0);
    good_job(other);
}

TEST_CASE("1,000 connections opened and dropped at once: none is left open", "[hostile]") {
    server_process& s = battery_server();
    REQUIRE(raise_fd_limit() >= 1100);
    connection watcher = s.connect();
    const auto before = stats_of(watcher);
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(s.address().port);
    ::inet_pton(AF_INET, "127.0.0.1", &to.sin_addr);
    std::vector<int> fds;
    for (int k = 0; k < 1000; ++k) {
        const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
        REQUIRE(fd >= 0);
        ::connect(fd, reinterpret_cast<const sockaddr*>(&to), sizeof to);  // EINPROGRESS
        fds.push_back(fd);
    }
    for (std::size_t k = 0; k < fds.size(); ++k) {
        if (k % 3 == 0) {
            const linger reset{1, 0};  // close with a reset
            ::setsockopt(fds[k], SOL_SOCKET, SO_LINGER, &reset, sizeof reset);
        } else if (k % 3 == 1) {
            ::send(fds[k], "{\"id\":1,\"mesh\":", 15, MSG_NOSIGNAL);  // half a request
        }
        ::close(fds[k]);
    }
    std::map<std::string, double> last;
    const bool settled = stats_until(
        watcher, 20s,
        // At most as many as before: a connection of an earlier case may close meanwhile.
        [&](const auto& st) { return st.at("open_connections") <= before.at("open_connections"); }, &last);
    INFO("open connections before " << before.at("open_connections") << ", now " << last["open_connections"]);
    CHECK(settled);
    const double accepted = last["connections_total"] - before.at("connections_total");
    std::cout << "1,000 dropped connections: " << accepted << " reached the server, all closed\n";
    CHECK(accepted <= 1001);
    CHECK(last["requests_in_flight"] <= 1);
    good_job(watcher);
    good_job_on_new_connection(s);
    CHECK(alive(s.pid()));
}

TEST_CASE("a client that disconnects mid-job: its jobs are dropped, nothing leaks", "[hostile][faults]") {
    server_process& s = battery_server();
    connection watcher = s.connect();
    const job big = benchmark_job(200000, 8);
    const binary_message big_binary = encode_binary_request("1", big);
    const std::string mid_json = encode_json_request("2", make_job(base_seed + 3, 20000));
    std::size_t rss_early = 0;
    constexpr int rounds = 10;
    for (int round = 0; round < rounds; ++round) {
        {
            connection c = s.connect();  // jobs in flight, then gone
            for (int k = 0; k < 4; ++k) c.send(big_binary, io_timeout);
            c.send(mid_json, io_timeout);
        }
        {
            connection c = s.connect();  // gone in the middle of sending a job
            c.send(big_binary.head, io_timeout);
            c.send(std::string_view(reinterpret_cast<const char*>(big_binary.sections[0].data()), 100000), io_timeout);
        }
        std::map<std::string, double> last;
        const bool settled = stats_until(
            watcher, 30s,
            [&](const auto& st) {
                return st.at("requests_in_flight") <= 1 && st.at("queue_depth") == 0 &&
                       st.at("pending_vertices") == 0 && st.at("open_connections") == 1;
            },
            &last);
        INFO("round " << round << ": in flight " << last["requests_in_flight"] << ", queued " << last["queue_depth"]
                      << ", pending vertices " << last["pending_vertices"] << ", open connections "
                      << last["open_connections"]);
        REQUIRE(settled);
        if (round == 2) rss_early = status_kib(s.pid(), "VmRSS");
    }
    const std::size_t rss_late = status_kib(s.pid(), "VmRSS");
    std::cout << "disconnects mid-job: RSS after round 3 " << rss_early / 1024 << " MiB, after round " << rounds << " "
              << rss_late / 1024 << " MiB\n";
    // Each round leaves ~35 MB of jobs behind: a leak would show seven times over.
    CHECK(rss_late < rss_early + 64 * 1024);
    good_job(watcher);
}

TEST_CASE("the battery's server stayed up; its peak RSS is bounded", "[hostile]") {
    server_process& s = battery_server();
    REQUIRE(alive(s.pid()));
    good_job_on_new_connection(s);
    const std::size_t hwm = status_kib(s.pid(), "VmHWM"), rss = status_kib(s.pid(), "VmRSS");
    std::cout << "battery server: peak RSS (VmHWM) " << hwm / 1024 << " MiB, RSS now " << rss / 1024 << " MiB (bound "
              << peak_rss_bound_mib << " MiB)\n";
    CHECK(hwm > 0);
    CHECK(hwm < peak_rss_bound_mib * 1024);
    CHECK(s.log().find("terminate") == std::string::npos);
}

// ===========================================================================
// Connections by the thousand, on a server of their own.
// ===========================================================================

#ifndef FFLIGHT_HOSTILE_OVER_TLS
TEST_CASE("2,000 idle connections: the first max-connections wait, the rest get busy; all usable", "[hostile]") {
    const rlim_t fds = raise_fd_limit();
    std::size_t n = 2000, limit = 1024;  // the documented default
    if (fds < n + 200) {
        n = static_cast<std::size_t>(fds) - 200;
        limit = n / 2;
        WARN("only " << fds << " file descriptors: " << n << " connections against a limit of " << limit);
    }
    server_process s = server_process::start({"--max-connections", std::to_string(limit), "--idle-timeout", "300"});
    std::vector<connection> conns;
    conns.reserve(n);
    for (std::size_t k = 0; k < n; ++k) conns.push_back(s.connect());

    // The refused get one `busy` line and the end of the stream; the
    // accepted hear nothing.
    std::vector<std::string> seen(n);
    std::vector<bool> closed(n, false);
    std::size_t closed_count = 0;
    const std::size_t expect_refused = n - limit;
    const auto deadline = clock_type::now() + 30s;
    auto quiet_until = clock_type::time_point::max();
    while (clock_type::now() < deadline && clock_type::now() < quiet_until) {
        std::vector<pollfd> ps;
        std::vector<std::size_t> index;
        for (std::size_t k = 0; k < n; ++k) {
            if (closed[k]) continue;
            ps.push_back({conns[k].native_handle(), POLLIN, 0});
            index.push_back(k);
        }
        if (::poll(ps.data(), ps.size(), 100) <= 0) continue;
        for (std::size_t i = 0; i < ps.size(); ++i) {
            if (!(ps[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
            const std::size_t k = index[i];
            char buf[1024];
            const ssize_t got = ::recv(ps[i].fd, buf, sizeof buf, MSG_DONTWAIT);
            if (got > 0)
                seen[k].append(buf, static_cast<std::size_t>(got));
            else if (got == 0 || (errno != EAGAIN && errno != EINTR)) {
                closed[k] = true;
                ++closed_count;
            }
        }
        if (closed_count >= expect_refused && quiet_until == clock_type::time_point::max()) {
            quiet_until = clock_type::now() + 1s;  // and then nothing more
        }
    }
    std::size_t busy = 0, accepted = 0, accepted_heard = 0;
    std::vector<std::size_t> open;
    for (std::size_t k = 0; k < n; ++k) {
        if (closed[k]) {
            if (seen[k].empty()) continue;
            const response r = decode_json_response(seen[k].substr(0, seen[k].find('\n')));
            if (!r.ok && r.code == error_code::busy && r.message.find("too many connections") != std::string::npos)
                ++busy;
        } else {
            ++accepted;
            if (!seen[k].empty()) ++accepted_heard;
            open.push_back(k);
        }
    }
    std::cout << n << " connections: " << accepted << " accepted and idle, " << closed_count << " closed, " << busy
              << " of them with busy\n";
    CHECK(accepted == limit);
    CHECK(closed_count == expect_refused);
    CHECK(busy == expect_refused);
    CHECK(accepted_heard == 0);

    // The idle ones are real sessions: jobs on a few of them, spread out.
    REQUIRE(!open.empty());
    for (std::size_t i = 0; i < open.size(); i += open.size() / 8 + 1) good_job(conns[open[i]]);
    good_job(conns[open.back()]);
    const auto st = stats_of(conns[open.front()]);
    CHECK(st.at("open_connections") == static_cast<double>(limit));
    const std::size_t hwm = status_kib(s.pid(), "VmHWM");
    std::cout << "with " << limit << " idle connections: server peak RSS " << hwm / 1024 << " MiB\n";
    CHECK(hwm < peak_rss_bound_mib * 1024);

    // Let them all go: a newcomer is served again.
    conns.clear();
    connection again;
    const auto until = clock_type::now() + 20s;
    for (;;) {
        again = s.connect();
        again.send(encode_simple_request("1", op_kind::health), io_timeout);
        const response r = again.receive(io_timeout);
        if (r.ok) break;
        REQUIRE(r.code == error_code::busy);
        REQUIRE(clock_type::now() < until);
        std::this_thread::sleep_for(100ms);
    }
    good_job(again);
    CHECK(stats_until(again, 20s, [](const auto& x) { return x.at("open_connections") == 1; }));
}
#endif  // FFLIGHT_HOSTILE_OVER_TLS
