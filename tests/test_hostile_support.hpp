// What the hostile-input battery (test_hostile_input.cpp) and the fault
// tests (test_hostile_faults.cpp) share: their seeds and timeouts, a minimal
// mesh, and the good job that follows every bad input, answered with the
// reference's colors; whether a server process lives, and whether it closes
// a connection.
#pragma once

#include <poll.h>
#include <sys/socket.h>
#include <sys/types.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "connection.hpp"
#include "fflight/random_scene.hpp"
#include "fflight/reference.hpp"
#include "server_process.hpp"
#include "test_support.hpp"

namespace fflight::hostile_test {

using namespace std::chrono_literals;
using client::connection;
using clock_type = std::chrono::steady_clock;

inline constexpr std::uint64_t base_seed = 4177;
inline constexpr auto io_timeout = 30s;

// A minimal valid mesh, for the JSON cases.
inline const std::string M = R"("mesh":{"positions":[0,0,0],"normals":[0,0,1]})";

// Not a zombie, not gone: /proc/PID/stat's state after the command name.
inline bool alive(pid_t pid) {
    std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
    std::string line;
    std::getline(f, line);
    const auto paren = line.rfind(')');
    return paren != std::string::npos && paren + 2 < line.size() && line[paren + 2] != 'Z';
}

inline job make_job(std::uint64_t seed, std::size_t vertices) {
    std::mt19937_64 rng(seed);
    random_scene_options o;
    o.vertices = vertices;
    return random_job(rng, o);
}

// A good job after a hostile input: sent on `c`, answered with the
// reference's colors. Alternates the encodings.
inline void good_job(connection& c) {
    static std::atomic<std::uint64_t> counter{0};
    const std::uint64_t k = counter++;
    const job j = make_job(base_seed + 100 + k, 257);
    const std::string id = "\"good-" + std::to_string(k) + "\"";
    if (k % 2 == 0)
        c.send(encode_json_request(id, j), io_timeout);
    else
        c.send(encode_binary_request(id, j), io_timeout);
    const response r = c.receive(io_timeout);
    INFO("the good job after it: " << (r.ok ? "ok" : std::string(to_string(r.code)) + ": " + r.message));
    REQUIRE(r.ok);
    CHECK(r.id == id);
    REQUIRE(r.colors.has_value());
    const color_difference d = compare_to_reference(j, *r.colors, color_tolerance);
    INFO(d.describe());
    CHECK(d.within(color_tolerance));
}

inline void good_job_on_new_connection(const test::server_process& s) {
    connection c = s.connect();
    good_job(c);
}

inline std::string describe(const response& r) {
    if (r.ok) return "ok (id " + r.id + ")";
    return std::string(to_string(r.code)) + " (id " + r.id + ", field '" + r.field + "'): " + r.message;
}

inline binary::section sec(binary::section_kind k, std::uint64_t bytes) {
    return {k, binary::section_format::float32, bytes};
}

// Whether the server ends the stream (end of file or reset) within
// `timeout`; what arrives before is appended to `seen`.
inline bool wait_closed(int fd, std::chrono::milliseconds timeout, std::string* seen = nullptr) {
    const auto deadline = clock_type::now() + timeout;
    char buf[4096];
    for (;;) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - clock_type::now()).count();
        if (left <= 0) return false;
        pollfd p{fd, POLLIN, 0};
        const int r = ::poll(&p, 1, static_cast<int>(left));
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) return false;
        const ssize_t n = ::recv(fd, buf, sizeof buf, MSG_DONTWAIT);
        if (n == 0) return true;
        if (n < 0) {
            if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
            return true;  // reset
        }
        if (seen) seen->append(buf, static_cast<std::size_t>(n));
    }
}

}  // namespace fflight::hostile_test
