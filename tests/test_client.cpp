// The fflight client end to end: its latency histogram against known distributions, then every
// subcommand run as a child process of the real `fflight` binary ($FFLIGHT) against a real
// fflightd ($FFLIGHTD) started by the test: health, light (demo mesh, an OBJ file, a scene file),
// verify, bench (closed loop, open loop, both encodings, two servers, reconnecting past a killed
// server), open-loop latency under a server stalled with SIGSTOP, and usage errors.
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <iostream>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "arrival_schedule.hpp"
#include "connection.hpp"
#include "demo_mesh.hpp"
#include "fflight/benchmark_scene.hpp"
#include "fflight/job_codec.hpp"
#include "fflight/reference.hpp"
#include "histogram.hpp"
#include "job_builder.hpp"
#include "mesh_io.hpp"
#include "ply.hpp"
#include "request_template.hpp"
#include "server_process.hpp"
#include "test_support.hpp"

extern char** environ;

using namespace fflight;
using namespace std::chrono_literals;
using client::arrival_schedule;
using client::histogram;
using fflight::test::temp_dir;
using fflight::test::write_file;
using test::server_process;
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// ---- running the fflight binary -----------------------------------------------------------

struct run_result {
    int status = -1;  // the exit status, or 128 + the signal
    bool timed_out = false;
    std::string out, err;
    std::string command;
};

std::ostream& operator<<(std::ostream& os, const run_result& r) {
    return os << "$ " << r.command << "\nexit " << r.status << (r.timed_out ? " (timed out)" : "") << "\n--- stdout:\n"
              << r.out << "--- stderr:\n"
              << r.err;
}

std::string fflight_path() {
    const char* p = std::getenv("FFLIGHT");
    if (!p || !*p) FAIL("set FFLIGHT to the fflight binary (ctest does)");
    return p;
}

// Runs `exe args...` with stdin from /dev/null, capturing stdout and stderr; killed after
// `timeout`.
run_result run_program(const std::string& exe, const std::vector<std::string>& args,
                       std::chrono::milliseconds timeout) {
    run_result r;
    r.command = exe;
    for (const auto& a : args) r.command += " " + a;

    int out[2], err[2];
    if (::pipe2(out, O_CLOEXEC) != 0 || ::pipe2(err, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, out[1], 1);
    posix_spawn_file_actions_adddup2(&actions, err[1], 2);
    std::vector<std::string> storage{exe};
    storage.insert(storage.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& s : storage) argv.push_back(s.data());
    argv.push_back(nullptr);
    pid_t pid = -1;
    const int spawned = ::posix_spawn(&pid, exe.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(out[1]);
    ::close(err[1]);
    if (spawned != 0) {
        ::close(out[0]);
        ::close(err[0]);
        throw std::runtime_error("cannot run " + exe + ": " + std::strerror(spawned));
    }

    const auto deadline = std::chrono::steady_clock::now() + timeout;
    pollfd fds[2] = {{out[0], POLLIN, 0}, {err[0], POLLIN, 0}};
    std::string* sinks[2] = {&r.out, &r.err};
    int open = 2;
    while (open > 0) {
        const auto left =
            std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
        if (left.count() <= 0) {
            r.timed_out = true;
            ::kill(pid, SIGKILL);
            break;
        }
        const int n = ::poll(fds, 2, static_cast<int>(left.count()));
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) break;
        for (int k = 0; k < 2; ++k) {
            if (fds[k].fd < 0 || fds[k].revents == 0) continue;
            char buf[65536];
            const ssize_t got = ::read(fds[k].fd, buf, sizeof buf);
            if (got > 0) {
                sinks[k]->append(buf, static_cast<std::size_t>(got));
            } else if (got == 0 || errno != EINTR) {
                ::close(fds[k].fd);
                fds[k].fd = -1;
                --open;
            }
        }
    }
    for (auto& f : fds) {
        if (f.fd >= 0) ::close(f.fd);
    }
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    r.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return r;
}

run_result run_fflight(const std::vector<std::string>& args, std::chrono::milliseconds timeout = 90s) {
    return run_program(fflight_path(), args, timeout);
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// ---- files --------------------------------------------------------------------------------

// The 2×2×2 cube around the origin with a normal per face, faces counter-clockwise from outside.
std::string cube_obj() {
    const int faces[6][4] = {{1, 4, 3, 2}, {5, 6, 7, 8}, {1, 2, 6, 5}, {4, 8, 7, 3}, {1, 5, 8, 4}, {2, 3, 7, 6}};
    std::string obj =
        "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n"
        "vn 0 0 -1\nvn 0 0 1\nvn 0 -1 0\nvn 0 1 0\nvn -1 0 0\nvn 1 0 0\n";
    for (int f = 0; f < 6; ++f) {
        obj += "f";
        for (const int v : faces[f]) obj += " " + std::to_string(v) + "//" + std::to_string(f + 1);
        obj += "\n";
    }
    return obj;
}

bool has_png_signature(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    char head[8] = {};
    in.read(head, 8);
    return in.gcount() == 8 && std::memcmp(head, "\x89PNG\r\n\x1a\n", 8) == 0;
}

// The lit colors of a PLY written by `fflight light`: one per vertex, each channel a whole
// number of 255ths in [0, 1], and not all the same.
void check_lit_ply(const client::triangle_mesh& lit, std::size_t vertices) {
    CHECK(lit.vertex_count() == vertices);
    REQUIRE(lit.colors.size() == lit.vertex_count());
    bool in_range = true, varied = false;
    for (const auto& c : lit.colors) {
        for (int k = 0; k < 4; ++k) {
            const float v = c[k] * 255.0f;
            in_range &= v >= 0.0f && v <= 255.0f && std::abs(v - std::round(v)) < 1e-3f;
        }
        varied |= c != lit.colors.front();
    }
    CHECK(in_range);
    CHECK(varied);
}

// A port on 127.0.0.1 that nothing listens on (bound, then released).
std::uint16_t free_port() {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    REQUIRE(fd >= 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    REQUIRE(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
    socklen_t len = sizeof a;
    REQUIRE(::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0);
    ::close(fd);
    return ntohs(a.sin_port);
}

// A listener on 127.0.0.1 that is not fflightd: to every connection's first bytes it answers
// "HTTP/1.1 400 Bad Request", then reads on until the client closes. One connection at a time.
class http_400_listener {
  public:
    http_400_listener() {
        fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        REQUIRE(fd_ >= 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        REQUIRE(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
        REQUIRE(::listen(fd_, 16) == 0);
        socklen_t len = sizeof a;
        REQUIRE(::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len) == 0);
        port_ = ntohs(a.sin_port);
        thread_ = std::thread([this] { serve(); });
    }
    ~http_400_listener() {
        stop_ = true;
        thread_.join();
        ::close(fd_);
    }
    std::string address() const { return "127.0.0.1:" + std::to_string(port_); }

  private:
    // Waits up to 100 ms for `fd` to be readable.
    static bool readable(int fd) {
        pollfd p{fd, POLLIN, 0};
        return ::poll(&p, 1, 100) > 0;
    }
    void serve() {
        while (!stop_) {
            if (!readable(fd_)) continue;
            const int c = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
            if (c < 0) continue;
            bool answered = false;
            char buf[65536];
            while (!stop_) {
                if (!readable(c)) continue;
                const ssize_t n = ::read(c, buf, sizeof buf);
                if (n <= 0) break;
                if (!answered) {
                    const char reply[] = "HTTP/1.1 400 Bad Request\r\n\r\n";
                    answered = ::write(c, reply, sizeof reply - 1) == static_cast<ssize_t>(sizeof reply - 1);
                }
            }
            ::close(c);
        }
    }

    int fd_ = -1;
    std::uint16_t port_ = 0;
    std::atomic<bool> stop_{false};
    std::thread thread_;
};

// ---- bench --------------------------------------------------------------------------------

json bench_json(const run_result& r) {
    INFO(r);
    REQUIRE(r.status == 0);
    json j;
    REQUIRE_NOTHROW(j = json::parse(r.out));
    return j;
}

// The same for an open loop whose counts, not its timing, a test checks: a machine slowed down
// (sanitizers, other tests beside it) may send some jobs late, which makes the run exit 1 saying
// "fell behind its rate" and nothing else.
json open_loop_json(const run_result& r) {
    INFO(r);
    const bool late_only = r.status == 1 && contains(r.err, "fell behind its rate") && !contains(r.err, "error");
    REQUIRE((r.status == 0 || late_only));
    json j;
    REQUIRE_NOTHROW(j = json::parse(r.out));
    return j;
}

void check_latency_order(const json& latency) {
    INFO(latency.dump());
    const double min = latency.at("min"), p50 = latency.at("p50"), p90 = latency.at("p90"), p99 = latency.at("p99"),
                 p999 = latency.at("p999"), max = latency.at("max");
    CHECK(min > 0.0);
    CHECK(min <= p50);
    CHECK(p50 <= p90);
    CHECK(p90 <= p99);
    CHECK(p99 <= p999);
    CHECK(p999 <= max);
}

// A healthy run: jobs done, nothing failed, the percentiles in order.
void check_healthy_bench(const json& report) {
    INFO(report.dump(2));
    CHECK(report.at("jobs").get<std::uint64_t>() > 0);
    CHECK(report.at("jobs_per_s").get<double>() > 0.0);
    CHECK(report.at("vertices_per_s").get<double>() > 0.0);
    CHECK(report.at("errors").is_object());
    CHECK(report.at("errors").empty());
    check_latency_order(report.at("latency_ms"));
    check_latency_order(report.at("latency_uncorrected_ms"));
    // CPU time over wall time: between nothing and every core of the machine.
    const double cores = report.at("client_cpu_cores").get<double>();
    CHECK(cores > 0.0);
    CHECK(cores <= static_cast<double>(std::thread::hardware_concurrency()) + 0.05);
}

double server_jobs(const server_process& s) {
    client::connection c = s.connect();
    c.send(encode_simple_request("1", op_kind::stats), 10s);
    const response r = c.receive(10s);
    REQUIRE(std::holds_alternative<stats_snapshot>(r.body));
    for (const auto& [name, value] : std::get<stats_snapshot>(r.body).values) {
        if (name == "jobs") return value;
    }
    FAIL("no \"jobs\" in the server's stats");
    return -1;
}

}  // namespace

// ---- the histogram ------------------------------------------------------------------------

TEST_CASE("histogram: a uniform distribution's percentiles within 1/128", "[client]") {
    histogram h;
    for (std::uint64_t v = 1; v <= 100000; ++v) h.record(v);
    CHECK(h.count() == 100000);
    CHECK(h.min() == 1);
    CHECK(h.max() == 100000);
    CHECK(h.mean() == Approx(50000.5));
    CHECK(h.percentile(0) == 1);
    CHECK(h.percentile(100) == 100000);
    for (const double p : {1.0, 10.0, 25.0, 50.0, 75.0, 90.0, 99.0, 99.9, 99.99}) {
        const double exact = p * 1000.0;  // the smallest v with p% of the values <= v
        const auto got = static_cast<double>(h.percentile(p));
        INFO("p" << p << " = " << got << ", exactly " << exact);
        CHECK(got >= exact - 1.0);
        CHECK(got <= exact * (1.0 + 1.0 / 128.0));
    }
    std::uint64_t last = 0;
    for (double p = 0; p <= 100.0; p += 0.5) {
        CHECK(h.percentile(p) >= last);
        last = h.percentile(p);
    }
}

TEST_CASE("histogram: exact percentiles of small values, whatever the rounding of p / 100", "[client]") {
    // Values below 128 have a bucket each: the percentiles are exact.
    histogram h;
    for (std::uint64_t v = 1; v <= 100; ++v) h.record(v);
    for (std::uint64_t p = 1; p <= 100; ++p) {
        INFO("p" << p);
        CHECK(h.percentile(static_cast<double>(p)) == p);  // 0.07 * 100 is 7.000000000000001
    }
    CHECK(h.percentile(0.5) == 1);
    CHECK(h.percentile(99.5) == 100);

    // 99.9% of 1000 values is 999 of them (99.9 / 100 * 1000 is 999.0000000000001).
    histogram tail;
    for (int k = 0; k < 999; ++k) tail.record(10);
    tail.record(1000000);
    CHECK(tail.percentile(99.9) == 10);
    CHECK(tail.percentile(99.95) == 1000000);
}

TEST_CASE("histogram: a constant is every percentile exactly", "[client]") {
    for (const std::uint64_t value : {std::uint64_t{0}, std::uint64_t{1}, std::uint64_t{127}, std::uint64_t{1234567},
                                      std::uint64_t{987654321987}}) {
        histogram h;
        for (int k = 0; k < 1000; ++k) h.record(value);
        INFO("value " << value);
        CHECK(h.min() == value);
        CHECK(h.max() == value);
        CHECK(h.mean() == Approx(static_cast<double>(value)));
        for (const double p : {0.0, 0.1, 50.0, 90.0, 99.0, 99.999, 100.0}) CHECK(h.percentile(p) == value);
    }
}

TEST_CASE("histogram: a two-point distribution, 90% at 1 ms and 10% at 100 ms", "[client]") {
    constexpr std::uint64_t fast = 1000000, slow = 100000000;  // ns
    const auto near = [](std::uint64_t got, std::uint64_t want) {
        return static_cast<double>(got) >= static_cast<double>(want) &&
               static_cast<double>(got) <= static_cast<double>(want) * (1.0 + 1.0 / 128.0);
    };
    for (const std::uint64_t n : {10, 100, 1000, 12340, 100000}) {
        histogram h;
        for (std::uint64_t k = 0; k < n; ++k) h.record(k % 10 == 9 ? slow : fast);
        INFO(n << " values: p50 " << h.percentile(50) << ", p90 " << h.percentile(90) << ", p91 " << h.percentile(91));
        CHECK(h.min() == fast);
        CHECK(h.max() == slow);
        CHECK(h.percentile(0) == fast);
        CHECK(near(h.percentile(10), fast));
        CHECK(near(h.percentile(50), fast));
        CHECK(near(h.percentile(90), fast));
        CHECK(near(h.percentile(91), slow));
        CHECK(near(h.percentile(99), slow));
        CHECK(near(h.percentile(99.9), slow));
        CHECK(h.percentile(100) == slow);
        CHECK(h.mean() == Approx(0.9 * fast + 0.1 * slow));
    }
}

TEST_CASE("histogram: an empty one reports zeros", "[client]") {
    const histogram h;
    CHECK(h.count() == 0);
    CHECK(h.min() == 0);
    CHECK(h.max() == 0);
    CHECK(h.mean() == 0.0);
    for (const double p : {0.0, 50.0, 99.0, 100.0}) CHECK(h.percentile(p) == 0);

    histogram merged;
    merged.merge(h);
    CHECK(merged.count() == 0);
    CHECK(merged.min() == 0);
    CHECK(merged.percentile(50) == 0);
}

TEST_CASE("histogram: merging two equals recording all values in one", "[client]") {
    std::mt19937_64 rng(42);
    std::lognormal_distribution<double> latency(std::log(2e6), 1.0);  // ns, around 2 ms
    histogram a, b, all;
    for (int k = 0; k < 50000; ++k) {
        const auto v = static_cast<std::uint64_t>(latency(rng));
        (k % 3 == 0 ? a : b).record(v);
        all.record(v);
    }
    histogram empty_first;
    empty_first.merge(a);
    empty_first.merge(b);
    a.merge(b);
    for (const histogram* m : {&a, &empty_first}) {
        CHECK(m->count() == all.count());
        CHECK(m->min() == all.min());
        CHECK(m->max() == all.max());
        CHECK(m->mean() == Approx(all.mean()));
        for (double p = 0; p <= 100.0; p += 0.25) {
            INFO("p" << p);
            CHECK(m->percentile(p) == all.percentile(p));
        }
        CHECK(m->percentile(99.99) == all.percentile(99.99));
    }
}

TEST_CASE("histogram: values of hours in nanoseconds, and the largest value", "[client]") {
    constexpr std::uint64_t hour = 3600ull * 1000000000ull;
    histogram h;
    const std::vector<std::uint64_t> values = {1, hour / 2, hour, 2 * hour, 5 * hour, 24 * hour};
    for (const auto v : values) h.record(v);
    CHECK(h.min() == 1);
    CHECK(h.max() == 24 * hour);
    CHECK(h.percentile(100) == 24 * hour);
    CHECK(h.mean() == Approx((1.0 + 32.5 * static_cast<double>(hour)) / 6.0));
    for (std::size_t k = 1; k < values.size(); ++k) {
        const double p = 100.0 * static_cast<double>(k + 1) / static_cast<double>(values.size());
        const auto got = static_cast<double>(h.percentile(p - 1e-9));
        const auto want = static_cast<double>(values[k]);
        INFO("p" << p << " = " << got << ", want " << want);
        CHECK(got >= want);
        CHECK(got <= want * (1.0 + 1.0 / 128.0));
    }

    histogram top;
    top.record(UINT64_MAX);
    top.record(UINT64_MAX - 1);
    CHECK(top.max() == UINT64_MAX);
    CHECK(top.min() == UINT64_MAX - 1);
    CHECK(top.percentile(50) >= UINT64_MAX - 1);
    CHECK(top.percentile(100) == UINT64_MAX);
}

// ---- the subcommands against a real server -------------------------------------------------

TEST_CASE("fflight health: 0 when ready, 2 when nothing listens", "[client]") {
    server_process s = server_process::start();
    const run_result ready = run_fflight({"health", "--server", s.address().to_string()});
    INFO(ready);
    CHECK(ready.status == 0);
    CHECK(contains(ready.out, "ready"));

    const std::string nowhere = "127.0.0.1:" + std::to_string(free_port());
    const run_result down = run_fflight({"health", "--server", nowhere, "--timeout", "2"});
    INFO(down);
    CHECK(down.status == 2);
    CHECK(contains(down.out, nowhere));
    CHECK(contains(down.out, "unreachable"));
}

TEST_CASE("fflight light: the demo mesh and an OBJ file, read back as PLY, with a PNG", "[client]") {
    server_process s = server_process::start();
    temp_dir dir("fflight_client");
    const std::string server = s.address().to_string();

    SECTION("the demo mesh") {
        const run_result r =
            run_fflight({"light", "--server", server, "-o", dir.file("demo.ply"), "--png", dir.file("demo.png")});
        INFO(r);
        REQUIRE(r.status == 0);
        CHECK(contains(r.out, "the demo mesh"));
        const std::size_t vertices = client::demo_mesh().vertex_count();
        check_lit_ply(client::read_ply(dir.file("demo.ply")), vertices);
        CHECK(has_png_signature(dir.file("demo.png")));
    }
    SECTION("an OBJ file, in both encodings") {
        write_file(dir.file("cube.obj"), cube_obj());
        const client::triangle_mesh input = client::load_mesh(dir.file("cube.obj"));
        REQUIRE(input.vertex_count() >= 8);
        for (const std::string encoding : {"json", "binary"}) {
            const std::string ply = dir.file("cube-" + encoding + ".ply");
            const std::string png = dir.file("cube-" + encoding + ".png");
            const run_result r = run_fflight(
                {"light", dir.file("cube.obj"), "--server", server, "--encoding", encoding, "-o", ply, "--png", png});
            INFO(r);
            REQUIRE(r.status == 0);
            const client::triangle_mesh lit = client::read_ply(ply);
            check_lit_ply(lit, input.vertex_count());
            CHECK(lit.indices == input.indices);
            CHECK(has_png_signature(png));
        }
    }
}

TEST_CASE("fflight light --scene: one red directional light and no ambient light", "[client]") {
    server_process s = server_process::start();
    temp_dir dir("fflight_client");
    write_file(dir.file("cube.obj"), cube_obj());
    write_file(dir.file("red.json"),
               R"({"lights": [{"ambient": [0, 0, 0, 1], "diffuse": [1, 0, 0, 1],
                               "specular": [0, 0, 0, 1], "position": [0, 0.6, 0.8, 0]}],
                   "light_model": {"ambient": [0, 0, 0, 1]}})");
    const run_result r = run_fflight({"light", dir.file("cube.obj"), "--scene", dir.file("red.json"), "--server",
                                      s.address().to_string(), "-o", dir.file("red.ply")});
    INFO(r);
    REQUIRE(r.status == 0);
    CHECK(contains(r.out, "1 lights"));
    const client::triangle_mesh lit = client::read_ply(dir.file("red.ply"));
    check_lit_ply(lit, client::load_mesh(dir.file("cube.obj")).vertex_count());
    float red = 0.0f;
    bool green_or_blue = false;
    for (const auto& c : lit.colors) {
        red = std::max(red, c.r);
        green_or_blue |= c.g != 0.0f || c.b != 0.0f;
    }
    CHECK_FALSE(green_or_blue);
    // The +z face: diffuse 0.8 × n·l 0.8.
    CHECK(red == Approx(std::round(0.64f * 255.0f) / 255.0f));
}

float max_abs(const glm::vec4& d) { return std::max({std::abs(d.r), std::abs(d.g), std::abs(d.b), std::abs(d.a)}); }

// The CPU reference's colors of `mesh` lit by `s`: the array `which` of fflight light --colors,
// 4 floats per vertex.
std::vector<glm::vec4> reference_colors(const client::triangle_mesh& mesh, const scene& s, const std::string& which) {
    scene plain = s;
    plain.output.format = color_format::float32;
    const job j = client::make_job(mesh, plain);
    lit_colors out = lit_colors::allocate(j.scene, j.mesh.vertex_count);
    reference_light(j, out);
    REQUIRE_FALSE(out.front_secondary.empty());
    std::vector<glm::vec4> colors(mesh.vertex_count());
    for (std::size_t v = 0; v < colors.size(); ++v) {
        const float* p = out.front.as<float>() + 4 * v;
        const float* q = out.front_secondary.as<float>() + 4 * v;
        const glm::vec4 primary(p[0], p[1], p[2], p[3]), secondary(q[0], q[1], q[2], 1.0f);
        if (which == "primary") colors[v] = primary;
        if (which == "secondary") colors[v] = secondary;
        if (which == "sum") colors[v] = glm::clamp(primary + glm::vec4(glm::vec3(secondary), 0.0f), 0.0f, 1.0f);
    }
    return colors;
}

TEST_CASE("fflight light: separate specular color writes primary + secondary, or the array asked for", "[client]") {
    server_process s = server_process::start();
    temp_dir dir("fflight_client");
    write_file(dir.file("cube.obj"), cube_obj());
    const client::triangle_mesh mesh = client::load_mesh(dir.file("cube.obj"));
    for (const std::string format : {"float32", "unorm8"}) {
        // A white highlight on a red face: the sum saturates red and brightens green and blue.
        const std::string text = R"({"lights": [{"specular": [1, 1, 1, 1], "position": [0, 0.6, 0.8, 0]}],
            "material": {"front": {"diffuse": [0.7, 0.1, 0.1, 1], "specular": [0.9, 0.9, 0.9, 1],
                                   "shininess": 8}},
            "light_model": {"color_control": "separate_specular_color"},
            "output": {"format": ")" +
                                 format + R"("}})";
        write_file(dir.file("spec.json"), text);
        const scene sc = decode_scene(text);
        REQUIRE(sc.has_secondary());
        const std::vector<glm::vec4> sum = reference_colors(mesh, sc, "sum");
        const std::vector<glm::vec4> primary = reference_colors(mesh, sc, "primary");
        for (const std::string encoding : {"json", "binary"}) {
            for (const std::string which : {"", "sum", "primary", "secondary"}) {
                const std::string ply = dir.file("spec.ply");
                std::vector<std::string> args{"light",      dir.file("cube.obj"),
                                              "--scene",    dir.file("spec.json"),
                                              "--server",   s.address().to_string(),
                                              "--encoding", encoding,
                                              "-o",         ply};
                if (!which.empty()) args.insert(args.end(), {"--colors", which});
                const run_result r = run_fflight(args);
                INFO(format << " " << encoding << "\n" << r);
                REQUIRE(r.status == 0);
                const client::triangle_mesh lit = client::read_ply(ply);
                REQUIRE(lit.colors.size() == mesh.vertex_count());
                const std::vector<glm::vec4> expected = reference_colors(mesh, sc, which.empty() ? "sum" : which);
                // 8 bits in the PLY; with unorm8 responses primary and secondary are rounded apart.
                float worst = 0.0f;
                bool differs_from_primary = false;
                for (std::size_t v = 0; v < expected.size(); ++v) {
                    worst = std::max(worst, max_abs((lit.colors[v] - expected[v])));
                    differs_from_primary |= max_abs((lit.colors[v] - primary[v])) > 10.0f / 255.0f;
                }
                CHECK(worst * 255.0f <= 1.5f);
                CHECK(differs_from_primary == (which != "primary"));
            }
        }
        // The reference's sum differs from its primary somewhere (the test means something).
        bool any = false;
        for (std::size_t v = 0; v < sum.size(); ++v) any |= sum[v] != primary[v];
        CHECK(any);
    }
}

TEST_CASE("fflight light: a point cloud with normals is lit, one without them refused", "[client]") {
    server_process s = server_process::start();
    temp_dir dir("fflight_client");
    std::string with =
        "ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\nend_header\n";
    std::string without = "";
    for (const char* p : {"1 0 0", "-1 0 0", "0 1 0", "0 -1 0", "0 0 1", "0 0 -1"}) {
        with += std::string(p) + " " + p + "\n";
        without += std::string("v ") + p + "\n";
    }
    write_file(dir.file("points.ply"), with);
    write_file(dir.file("bare.obj"), without);
    const run_result lit = run_fflight({"light", dir.file("points.ply"), "--server", s.address().to_string(), "-o",
                                        dir.file("lit.ply"), "--png", dir.file("lit.png")});
    INFO(lit);
    REQUIRE(lit.status == 0);
    const client::triangle_mesh m = client::read_ply(dir.file("lit.ply"));
    check_lit_ply(m, 6);
    CHECK(m.triangle_count() == 0);
    CHECK(has_png_signature(dir.file("lit.png")));

    const run_result refused =
        run_fflight({"light", dir.file("bare.obj"), "--server", s.address().to_string(), "-o", dir.file("bare.ply")});
    INFO(refused);
    CHECK(refused.status == 1);
    CHECK(contains(refused.err, "without normals"));
    CHECK_FALSE(fs::exists(dir.file("bare.ply")));
}

TEST_CASE("fflight light: --face, --colors and --crease-angle accept only their values", "[client]") {
    for (const auto& [option, value] :
         {std::pair<std::string, std::string>{"--face", "sideways"}, {"--colors", "both"}, {"--crease-angle", "200"}}) {
        const run_result r = run_fflight({"light", option, value, "-o", "/nonexistent/x.ply"});
        INFO(r);
        CHECK(r.status == 2);
        CHECK(contains(r.err, option));
        CHECK(contains(r.err, value));
    }
}

TEST_CASE("fflight light --scene: an invalid field names itself and fails", "[client]") {
    server_process s = server_process::start();
    temp_dir dir("fflight_client");
    write_file(dir.file("cube.obj"), cube_obj());
    const std::string server = s.address().to_string();
    const std::pair<std::string, std::string> cases[] = {
        {R"({"lights": [{"spot_cutoff": 95}]})", "lights[0].spot_cutoff"},
        {R"({"lights": [{}, {"spot_cutof": 45}]})", "lights[1].spot_cutof"},
        {R"({"material": {"front": {"shininess": 200}}})", "material.front.shininess"},
        {R"({"output": {"format": "rgb565"}})", "output.format"},
    };
    for (const auto& [text, field] : cases) {
        write_file(dir.file("bad.json"), text);
        const run_result r = run_fflight({"light", dir.file("cube.obj"), "--scene", dir.file("bad.json"), "--server",
                                          server, "-o", dir.file("bad.ply")});
        INFO(text << "\n" << r);
        CHECK(r.status != 0);
        CHECK_FALSE(r.timed_out);
        CHECK(contains(r.err, field));
        CHECK_FALSE(fs::exists(dir.file("bad.ply")));
    }
}

TEST_CASE("fflight verify passes against a real server", "[client]") {
    server_process s = server_process::start();
    const run_result r =
        run_fflight({"verify", "--server", s.address().to_string(), "--jobs", "5", "--vertices", "500"});
    INFO(r);
    CHECK(r.status == 0);
    CHECK(contains(r.out, "PASS"));
    CHECK_FALSE(contains(r.out, "FAIL"));
    CHECK(contains(r.out, "5 jobs"));
}

TEST_CASE("fflight verify: jobs refused by the server FAIL, saying by which code and why", "[client][verify_fail]") {
    temp_dir dir("fflight_client");
    const std::string token_file = dir.file("token");
    write_file(token_file, "verify-token-0123456789abcdef\n");
    server_process s = server_process::start({"--token-file", token_file});
    const std::uint64_t jobs = 3;
    const std::vector<std::string> args = {
        "verify", "--server", s.address().to_string(), "--jobs", std::to_string(jobs), "--vertices", "100"};
    SECTION("without the token, --quiet: the summary says every job was refused, and why") {
        auto quiet = args;
        quiet.push_back("--quiet");
        const run_result r = run_fflight(quiet);
        INFO(r);
        CHECK(r.status == 1);
        CHECK(contains(r.out, "FAIL"));
        CHECK_FALSE(contains(r.out, "PASS"));
        CHECK(contains(r.out, "0 checked"));
        // As bench says the server's errors: code, count, field and the server's message.
        CHECK(contains(r.out, std::to_string(jobs) + " refused (unauthorized " + std::to_string(jobs) +
                                  ": token: this server requires a token"));
        CHECK(contains(r.out, "no job checked"));
    }
    SECTION("with it: PASS, every job checked") {
        auto with = args;
        with.insert(with.end(), {"--token-file", token_file});
        const run_result r = run_fflight(with);
        INFO(r);
        CHECK(r.status == 0);
        CHECK(contains(r.out, std::to_string(jobs) + " checked"));
        CHECK(contains(r.out, "PASS"));
    }
}

TEST_CASE("fflight bench against a healthy server: no errors, ordered percentiles", "[client]") {
    server_process s = server_process::start();
    const std::string server = s.address().to_string();
    const std::vector<std::string> closed = {"bench", "--server",      server, "--duration", "2",   "--warmup",
                                             "0.5",   "--concurrency", "8",    "--vertices", "500", "--timeout",
                                             "10",    "--json"};

    SECTION("closed loop, binary") {
        const json report = bench_json(run_fflight(closed));
        check_healthy_bench(report);
        CHECK(report.at("mode") == "closed");
        CHECK(report.at("encoding") == "binary");
        CHECK(report.at("connections") == 8);
        CHECK(report.at("seconds").get<double>() == Approx(2.0).epsilon(0.25));
    }
    SECTION("closed loop, JSON") {
        auto args = closed;
        args.insert(args.end(), {"--encoding", "json"});
        const json report = bench_json(run_fflight(args));
        check_healthy_bench(report);
        CHECK(report.at("encoding") == "json");
    }
    SECTION("closed loop, a number of requests") {
        const json report =
            bench_json(run_fflight({"bench", "--server", server, "--requests", "200", "--warmup", "0", "--concurrency",
                                    "4", "--vertices", "200", "--timeout", "10", "--json"}));
        check_healthy_bench(report);
        CHECK(report.at("jobs") == 200);
    }
    SECTION("open loop at 200 jobs/s") {
        const json report =
            open_loop_json(run_fflight({"bench", "--server", server, "--rate", "200", "--duration", "2", "--warmup",
                                        "0.5", "--vertices", "500", "--timeout", "10", "--json"}));
        check_healthy_bench(report);
        CHECK(report.at("mode") == "open");
        CHECK(report.at("rate") == 200.0);
        const auto jobs = report.at("jobs").get<std::uint64_t>();
        CHECK(jobs >= 398);
        CHECK(jobs <= 402);
        // The rate is the count above; jobs/s divides it by the time until the last answer, which
        // a busy machine (a cold PoCL cache compiling beside this test) stretches: never faster than
        // offered, and not slower than half.
        const double rate = report.at("jobs_per_s").get<double>();
        CHECK(rate <= 200.0 * 1.02);
        CHECK(rate >= 100.0);
    }
    SECTION("the text report") {
        const run_result r = run_fflight({"bench", "--server", server, "--duration", "1", "--warmup", "0.2",
                                          "--concurrency", "2", "--vertices", "200", "--timeout", "10"});
        INFO(r);
        CHECK(r.status == 0);
        CHECK(contains(r.out, "0 errors"));
        CHECK(contains(r.out, "throughput:"));
        CHECK(contains(r.out, "p99"));
    }
}

TEST_CASE("fflight bench --requests N measures N jobs after the warm-up", "[client][bench_requests]") {
    server_process s = server_process::start();
    const std::string server = s.address().to_string();
    const double before = server_jobs(s);
    SECTION("the default warm-up, by time") {
        const std::uint64_t n = 50;
        const json report = bench_json(run_fflight({"bench", "--server", server, "--requests", std::to_string(n),
                                                    "--concurrency", "2", "--vertices", "200", "--json"}));
        check_healthy_bench(report);
        CHECK(report.at("jobs") == n);
        CHECK(server_jobs(s) - before > static_cast<double>(n));  // the warm-up's jobs too
    }
    SECTION("a warm-up by a count") {
        const std::uint64_t warmup = 30, n = 40;
        const json report =
            bench_json(run_fflight({"bench", "--server", server, "--requests", std::to_string(n), "--warmup-requests",
                                    std::to_string(warmup), "--concurrency", "3", "--vertices", "200", "--json"}));
        check_healthy_bench(report);
        CHECK(report.at("jobs") == n);
        CHECK(server_jobs(s) - before == static_cast<double>(warmup + n));
    }
    SECTION("a warm-up by a count before an open loop's duration") {
        const std::uint64_t warmup = 20;
        const double rate = 200, seconds = 1;
        const json report =
            open_loop_json(run_fflight({"bench", "--server", server, "--rate", "200", "--duration", "1",
                                        "--warmup-requests", std::to_string(warmup), "--vertices", "200", "--json"}));
        check_healthy_bench(report);
        const double jobs = report.at("jobs").get<double>();
        CHECK(jobs >= rate * seconds - 2);
        CHECK(jobs <= rate * seconds + 2);
        CHECK(server_jobs(s) - before == Approx(jobs + warmup).margin(2));
    }
}

TEST_CASE("fflight bench counts the connections it cannot open as connection_error, and fails",
          "[client][bench_connect]") {
    const std::string nowhere = "127.0.0.1:" + std::to_string(free_port());
    SECTION("no server at all") {
        for (const std::string mode : {"closed", "open"}) {
            std::vector<std::string> args = {"bench", "--server", nowhere, "--duration",
                                             "1",     "--warmup", "0",     "--json"};
            const int connections = 3;
            if (mode == "closed")
                args.insert(args.end(), {"--concurrency", std::to_string(connections)});
            else
                args.insert(args.end(), {"--rate", "100", "--connections", std::to_string(connections)});
            const run_result r = run_fflight(args, 30s);
            INFO(r);
            CHECK(r.status == 1);
            CHECK(contains(r.err, "no job was measured"));
            CHECK(contains(r.err, "connection_error"));
            json report;
            REQUIRE_NOTHROW(report = json::parse(r.out));
            CHECK(report.at("jobs") == 0);
            // One per connection; the open loop's first jobs, due before the connections failed, too.
            const int errors = report.at("errors").value("connection_error", 0);
            if (mode == "closed")
                CHECK(errors == connections);
            else
                CHECK(errors >= connections);
        }
    }
    SECTION("one of two servers down") {
        server_process s = server_process::start();
        const int concurrency = 4;
        const run_result r =
            run_fflight({"bench", "--server", s.address().to_string() + "," + nowhere, "--duration", "1", "--warmup",
                         "0.2", "--concurrency", std::to_string(concurrency), "--vertices", "200", "--timeout", "10"},
                        30s);
        INFO(r);
        CHECK(r.status == 1);
        CHECK_FALSE(contains(r.out, " 0 errors"));
        // Connections alternate over the servers: half of them go to the dead one.
        CHECK(contains(r.out, "connection_error: " + std::to_string(concurrency / 2)));
        CHECK(contains(r.err, "connection_error " + std::to_string(concurrency / 2)));
        CHECK(contains(r.err, "connect " + nowhere));
    }
}

TEST_CASE("fflight bench ends with its last answer, not idling to the next second", "[client][bench_prompt]") {
    // The progress timer ticked each whole second from the start and the run waited for it: every
    // run lasted at least a second. 20 jobs take some milliseconds; the best of three runs, process
    // start included, well under a second leaves a loaded machine plenty of room.
    server_process s = server_process::start();
    auto best = std::chrono::steady_clock::duration::max();
    for (int run = 0; run < 3; ++run) {
        const auto start = std::chrono::steady_clock::now();
        const run_result r = run_fflight({"bench", "--server", s.address().to_string(), "--requests", "20", "--warmup",
                                          "0", "--concurrency", "2", "--vertices", "200", "--json"});
        best = std::min(best, std::chrono::steady_clock::now() - start);
        check_healthy_bench(bench_json(r));
    }
    INFO("the best of three runs took " << std::chrono::duration<double>(best).count() << " s");
    CHECK(best < 900ms);
}

TEST_CASE("fflight bench and verify name a server that does not speak fflight's protocol", "[client][not_fflight]") {
    http_400_listener http;
    const std::string said = http.address() + " does not speak fflight's protocol";
    SECTION("bench") {
        const run_result r = run_fflight({"bench", "--server", http.address(), "--requests", "5", "--warmup", "0",
                                          "--concurrency", "1", "--vertices", "100", "--timeout", "20", "--json"},
                                         60s);
        INFO(r);
        CHECK_FALSE(r.timed_out);
        CHECK(r.status == 1);
        CHECK(contains(r.err, said));
        CHECK(contains(r.err, "HTTP/1.1 400 Bad Request"));
        json report;
        REQUIRE_NOTHROW(report = json::parse(r.out));
        CHECK(report.at("jobs") == 0);
        CHECK(report.at("errors").value("unreadable_response", 0) >= 1);
    }
    SECTION("verify") {
        const run_result r = run_fflight(
            {"verify", "--server", http.address(), "--jobs", "1", "--vertices", "100", "--encoding", "json"}, 60s);
        INFO(r);
        CHECK(r.status == 1);
        CHECK(contains(r.err, said));
        CHECK(contains(r.err, "HTTP/1.1 400 Bad Request"));
    }
}

TEST_CASE("fflight bench prints the server's message with its error codes", "[client][bench_messages]") {
    temp_dir dir("fflight_client");
    const std::string token_file = dir.file("token");
    write_file(token_file, "bench-token-0123456789abcdef\n");
    server_process s = server_process::start({"--token-file", token_file});
    const run_result r = run_fflight({"bench", "--server", s.address().to_string(), "--requests", "10", "--warmup", "0",
                                      "--concurrency", "2", "--vertices", "100", "--timeout", "10"});
    INFO(r);
    CHECK(r.status == 1);
    CHECK(contains(r.err, "unauthorized 10: token: this server requires a token"));
}

// The verdict in the JSON report is the one stderr says and the exit status is.
void check_verdict_as_said(const run_result& r, const json& report) {
    INFO(r);
    INFO(report.dump(2));
    const json& verdict = report.at("verdict");
    CHECK(verdict.at("exit_status") == r.status);
    CHECK(verdict.at("reasons").empty() == (r.status == 0));
    for (const auto& reason : verdict.at("reasons"))
        CHECK(contains(r.err, "fflight bench: " + reason.get<std::string>()));
    const json& late = report.at("send_lateness");
    CHECK(late.at("late_after_ms") == 50.0);
    CHECK(late.at("sent_late").get<std::uint64_t>() <= late.at("sent").get<std::uint64_t>());
    CHECK(late.at("p99_ms").get<double>() <= late.at("max_ms").get<double>());
    CHECK(report.at("fell_behind") ==
          (late.at("sent_late").get<std::uint64_t>() * 100 > late.at("sent").get<std::uint64_t>()));
    CHECK(report.at("fell_behind") == contains(r.err, "fell behind its rate"));
}

TEST_CASE("fflight bench --json carries the warm-up's errors, the send lateness and the verdict",
          "[client][bench_json]") {
    temp_dir dir("fflight_client");
    const std::string token_file = dir.file("token");
    write_file(token_file, "bench-token-0123456789abcdef\n");
    server_process s = server_process::start({"--token-file", token_file});
    const std::uint64_t warmup = 10, requests = 40;
    const std::vector<std::string> args = {"bench",
                                           "--server",
                                           s.address().to_string(),
                                           "--rate",
                                           "200",
                                           "--requests",
                                           std::to_string(requests),
                                           "--warmup-requests",
                                           std::to_string(warmup),
                                           "--vertices",
                                           "100",
                                           "--timeout",
                                           "10"};
    SECTION("without the token: every job refused, in the warm-up too") {
        auto with_json = args;
        with_json.push_back("--json");
        const run_result r = run_fflight(with_json);
        INFO(r);
        CHECK(r.status == 1);
        json report;
        REQUIRE_NOTHROW(report = json::parse(r.out));
        check_verdict_as_said(r, report);
        CHECK(report.at("warmup").at("jobs") == 0);
        CHECK(report.at("warmup").at("errors").size() == 1);
        CHECK(report.at("warmup").at("errors").value("unauthorized", 0) == warmup);
        CHECK(report.at("errors").value("unauthorized", 0) == requests);
        CHECK(report.at("send_lateness").at("sent") == requests);
        bool says_warmup = false;
        for (const auto& reason : report.at("verdict").at("reasons"))
            says_warmup |= contains(reason.get<std::string>(), "errors during the warm-up");
        CHECK(says_warmup);
        CHECK(report.at("arrival") == "constant");
        CHECK(report.at("thresholds").empty());

        // The text report of the same load says the same counts.
        const run_result text = run_fflight(args);
        INFO(text);
        CHECK(text.status == 1);
        CHECK(contains(text.out, "warm-up (not measured): 0 jobs, " + std::to_string(warmup) + " errors"));
        CHECK(contains(text.out, "unauthorized: " + std::to_string(warmup)));
        CHECK(contains(text.out, " of " + std::to_string(requests) + " jobs, send lateness p99"));
    }
    SECTION("with the token: the warm-up's jobs counted, no reasons when it exits 0") {
        auto with = args;
        with.insert(with.end(), {"--token-file", token_file, "--json"});
        const run_result r = run_fflight(with);
        const json report = open_loop_json(r);
        check_verdict_as_said(r, report);
        CHECK(report.at("warmup").at("jobs") == warmup);
        CHECK(report.at("warmup").at("errors").empty());
        CHECK(report.at("send_lateness").at("sent") == requests);
        CHECK(report.at("jobs") == requests);
    }
}

TEST_CASE("fflight bench thresholds: met exits 0, failed exits 3 naming it, both listed in --json",
          "[client][bench_thresholds]") {
    server_process s = server_process::start();
    const std::vector<std::string> args = {"bench",
                                           "--server",
                                           s.address().to_string(),
                                           "--requests",
                                           "50",
                                           "--warmup",
                                           "0",
                                           "--concurrency",
                                           "2",
                                           "--vertices",
                                           "100",
                                           "--timeout",
                                           "10",
                                           "--json",
                                           "--max-p99",
                                           "10000"};
    SECTION("a limit a healthy run surely meets") {
        const run_result r = run_fflight(args);
        const json report = bench_json(r);
        check_healthy_bench(report);
        check_verdict_as_said(r, report);
        REQUIRE(report.at("thresholds").size() == 1);
        const json& th = report.at("thresholds")[0];
        CHECK(th.at("name") == "p99");
        CHECK(th.at("unit") == "ms");
        CHECK(th.at("limit") == 10000.0);
        CHECK(th.at("passed") == true);
        CHECK(th.at("measured").get<double>() == report.at("latency_ms").at("p99").get<double>());
    }
    SECTION("a limit no run can meet") {
        auto failing = args;
        failing.insert(failing.end(), {"--max-latency", "50:0.000001"});
        const run_result r = run_fflight(failing);
        INFO(r);
        CHECK(r.status == 3);
        CHECK(contains(r.err, "threshold --max-latency 50:1e-06 failed: latency p50 "));
        CHECK(contains(r.err, "over the limit 1e-06 ms"));
        json report;
        REQUIRE_NOTHROW(report = json::parse(r.out));
        check_verdict_as_said(r, report);
        CHECK(report.at("errors").empty());
        REQUIRE(report.at("thresholds").size() == 2);
        CHECK(report.at("thresholds")[0].at("name") == "p99");
        CHECK(report.at("thresholds")[0].at("passed") == true);
        CHECK(report.at("thresholds")[1].at("name") == "p50");
        CHECK(report.at("thresholds")[1].at("passed") == false);
        CHECK(report.at("thresholds")[1].at("measured").get<double>() ==
              report.at("latency_ms").at("p50").get<double>());
    }
    SECTION("the text report says them too") {
        auto text = args;
        text.erase(std::find(text.begin(), text.end(), "--json"));
        text.insert(text.end(), {"--max-latency", "50:0.000001", "--max-latency", "99.9:10000,90:10000"});
        const run_result r = run_fflight(text);
        INFO(r);
        CHECK(r.status == 3);
        CHECK(contains(r.out, "threshold --max-p99 10000: p99 "));
        CHECK(contains(r.out, "limit 10000 ms: passed"));
        CHECK(contains(r.out, "threshold --max-latency 50:1e-06: p50 "));
        CHECK(contains(r.out, "limit 1e-06 ms: FAILED"));
        // --max-latency repeated and comma-separated: every one judged.
        CHECK(contains(r.out, "threshold --max-latency 99.9:10000: p99.9 "));
        CHECK(contains(r.out, "threshold --max-latency 90:10000: p90 "));
    }
}

TEST_CASE("fflight bench --arrival poisson: the jobs of its seeded schedule, the seed in the report",
          "[client][bench_arrivals]") {
    server_process s = server_process::start();
    const double rate = 200, seconds = 1.5;
    const std::uint64_t seed = 7;
    const std::vector<std::string> args = {"bench",      "--server", s.address().to_string(),
                                           "--rate",     "200",      "--duration",
                                           "1.5",        "--warmup", "0",
                                           "--vertices", "100",      "--arrival",
                                           "poisson",    "--seed",   std::to_string(seed)};
    // The jobs measured are those due within the duration (no warm-up: from the start).
    arrival_schedule schedule(arrival_schedule::kind::poisson, rate, seed);
    std::uint64_t due = 0;
    while (schedule.next() < seconds) ++due;
    REQUIRE(due != static_cast<std::uint64_t>(rate * seconds));  // not the constant schedule's count
    auto with_json = args;
    with_json.push_back("--json");
    const run_result r = run_fflight(with_json);
    const json report = open_loop_json(r);
    check_healthy_bench(report);
    CHECK(report.at("arrival") == "poisson");
    CHECK(report.at("seed") == seed);
    CHECK(report.at("jobs") == due);
    CHECK(report.at("send_lateness").at("sent") == due);

    const run_result text = run_fflight(args);
    INFO(text);
    CHECK(contains(text.out, "(poisson arrivals, seed 7)"));
}

TEST_CASE("fflight bench --interval: a time series whose intervals add up to the run", "[client][bench_interval]") {
    server_process s = server_process::start();
    const double seconds = 2, interval = 0.5;
    const std::vector<std::string> args = {"bench",
                                           "--server",
                                           s.address().to_string(),
                                           "--duration",
                                           "2",
                                           "--warmup",
                                           "0.2",
                                           "--concurrency",
                                           "2",
                                           "--vertices",
                                           "100",
                                           "--timeout",
                                           "10",
                                           "--interval",
                                           "0.5",
                                           "--json"};
    const run_result r = run_fflight(args);
    const json report = bench_json(r);
    check_healthy_bench(report);
    const json& series = report.at("intervals");
    INFO(report.dump(2));
    // Four full intervals, and perhaps one more for the answers after the last.
    const double expected = seconds / interval;
    CHECK(static_cast<double>(series.size()) >= expected - 1);
    CHECK(static_cast<double>(series.size()) <= expected + 1);
    std::uint64_t jobs = 0, errors = 0;
    double at = 0;
    for (const auto& i : series) {
        jobs += i.at("jobs").get<std::uint64_t>();
        errors += i.at("errors").get<std::uint64_t>();
        CHECK(i.at("start_s").get<double>() == Approx(at).margin(1e-6));
        at = i.at("start_s").get<double>() + i.at("seconds").get<double>();
        if (i.at("jobs").get<std::uint64_t>() > 0) {
            CHECK(i.at("p50_ms").get<double>() <= i.at("p99_ms").get<double>());
            CHECK(i.at("p99_ms").get<double>() <= i.at("max_ms").get<double>());
            CHECK(i.at("max_ms").get<double>() <= report.at("latency_ms").at("max").get<double>());
        }
    }
    CHECK(jobs == report.at("jobs").get<std::uint64_t>());
    CHECK(errors == 0);
    // One line on stderr for each.
    std::size_t lines = 0;
    for (std::size_t p = r.err.find(" jobs ok, "); p != std::string::npos; p = r.err.find(" jobs ok, ", p + 1)) ++lines;
    CHECK(lines == series.size());
}

TEST_CASE("fflight bench gives up on a server that stops answering after --timeout", "[client]") {
    // Closed loop: each connection waits for its job's answer; at the end it waits --timeout
    // more, then counts the job as timed out.
    server_process s = server_process::start();
    const auto start = std::chrono::steady_clock::now();
    auto running = std::async(std::launch::async, [&] {
        return run_fflight({"bench", "--server", s.address().to_string(), "--duration", "1", "--warmup", "0",
                            "--concurrency", "4", "--vertices", "200", "--timeout", "1", "--json"},
                           30s);
    });
    std::this_thread::sleep_for(500ms);
    s.signal(SIGSTOP);
    const run_result r = running.get();
    const auto took = std::chrono::steady_clock::now() - start;
    s.signal(SIGCONT);
    INFO(r);
    CHECK_FALSE(r.timed_out);
    CHECK(r.status == 1);
    CHECK(took < 8s);
    json report;
    REQUIRE_NOTHROW(report = json::parse(r.out));
    CHECK(report.at("errors").value("timeout", 0) == 4);  // the one job in flight on each
    CHECK(report.at("jobs").get<std::uint64_t>() > 0);    // before the stop
}

TEST_CASE("fflight bench spreads its connections over two servers", "[client]") {
    server_process a = server_process::start(), b = server_process::start();
    const double a_before = server_jobs(a), b_before = server_jobs(b);
    const json report = bench_json(
        run_fflight({"bench", "--server", a.address().to_string() + "," + b.address().to_string(), "--duration", "1.5",
                     "--warmup", "0.3", "--concurrency", "4", "--vertices", "500", "--timeout", "10", "--json"}));
    check_healthy_bench(report);
    REQUIRE(report.at("servers").size() == 2);
    CHECK(report.at("servers")[0] == a.address().to_string());
    CHECK(report.at("servers")[1] == b.address().to_string());
    const double a_jobs = server_jobs(a) - a_before, b_jobs = server_jobs(b) - b_before;
    INFO("server A ran " << a_jobs << " jobs, server B " << b_jobs);
    CHECK(a_jobs > 0);
    CHECK(b_jobs > 0);
    // Two connections each, one job in flight per connection: about the same load.
    CHECK(std::min(a_jobs, b_jobs) > 0.5 * std::max(a_jobs, b_jobs));
    CHECK(a_jobs + b_jobs >= report.at("jobs").get<double>());
}

TEST_CASE("fflight bench reconnects past a server killed and restarted on the same port", "[client]") {
    // As through a load balancer whose replica dies: each connection's job in flight fails, the
    // connection is reopened to the same address (after backoff, while nothing listens), and the
    // run completes its jobs on the new server.
    const std::string address = "127.0.0.1:" + std::to_string(free_port());
    std::optional<server_process> first(server_process::start({"--listen", address}));
    constexpr std::uint64_t requests = 4000;
    constexpr int concurrency = 4;
    auto running = std::async(std::launch::async, [&] {
        return run_fflight(
            {"bench", "--server", address, "--requests", std::to_string(requests), "--warmup", "0", "--concurrency",
             std::to_string(concurrency), "--vertices", "200", "--timeout", "30", "--json"},
            120s);
    });
    // Kill it once it has done some of the work, not all of it.
    const auto give_up = std::chrono::steady_clock::now() + 30s;
    while (server_jobs(*first) < 200.0 && std::chrono::steady_clock::now() < give_up) std::this_thread::sleep_for(10ms);
    const double done_before_kill = server_jobs(*first);
    first->signal(SIGKILL);
    first->wait(10s);
    first.reset();
    std::this_thread::sleep_for(300ms);  // connections find nothing listening for a while
    server_process second = server_process::start({"--listen", address});
    const run_result r = running.get();
    INFO(r);
    INFO("the first server had done " << done_before_kill << " jobs when killed");
    REQUIRE(done_before_kill < static_cast<double>(requests));
    CHECK_FALSE(r.timed_out);
    CHECK(r.status <= 1);  // 1 when a job was in flight at the kill
    json report;
    REQUIRE_NOTHROW(report = json::parse(r.out));
    INFO(report.dump(2));
    const auto jobs = report.at("jobs").get<std::uint64_t>();
    const auto reconnects = report.at("reconnects").get<std::uint64_t>();
    std::uint64_t errors = 0;
    for (const auto& [code, n] : report.at("errors").items()) {
        CHECK(code == "connection_error");
        errors += n.get<std::uint64_t>();
    }
    // At most one in flight each when the server dies, and once more for a
    // connection that, reopened at once, was taken into the dying server's
    // listen queue before its exit closed it (seen under load: 6 errors and
    // 6 reconnects over 4 connections).
    CHECK(errors <= static_cast<std::uint64_t>(2 * concurrency));
    CHECK(jobs + errors == requests);
    CHECK(reconnects >= 1);
    CHECK(reconnects <= static_cast<std::uint64_t>(2 * concurrency));
    CHECK(server_jobs(second) > 0.0);  // the rest ran on the restarted server
    CHECK(contains(r.err, "reconnecting"));
}

TEST_CASE("fflight bench --token-file: load on a server that requires a token", "[client]") {
    temp_dir dir("fflight_client");
    const std::string secret = "bench-token-0123456789abcdef";
    const std::string token_file = dir.file("token");
    write_file(token_file, secret + "\n");
    server_process s = server_process::start({"--token-file", token_file});
    const std::vector<std::string> args = {"bench",      "--server",      s.address().to_string(),
                                           "--requests", "100",           "--warmup",
                                           "0",          "--concurrency", "2",
                                           "--vertices", "200",           "--timeout",
                                           "10",         "--json"};

    SECTION("with the token: no errors") {
        auto with = args;
        with.insert(with.end(), {"--token-file", token_file});
        const json report = bench_json(run_fflight(with));
        check_healthy_bench(report);
        CHECK(report.at("jobs") == 100);
    }
    SECTION("without it: every job refused as unauthorized, and the connections kept") {
        const run_result r = run_fflight(args);
        INFO(r);
        CHECK(r.status == 1);
        json report;
        REQUIRE_NOTHROW(report = json::parse(r.out));
        INFO(report.dump(2));
        CHECK(report.at("jobs") == 0);
        CHECK(report.at("errors").size() == 1);
        CHECK(report.at("errors").value("unauthorized", 0) == 100);
        CHECK(report.at("reconnects") == 0);
    }
    SECTION("an unreadable token file is a usage error naming it") {
        auto with = args;
        with.insert(with.end(), {"--token-file", dir.file("missing")});
        const run_result r = run_fflight(with);
        INFO(r);
        CHECK(r.status == 2);
        CHECK(contains(r.err, "missing"));
    }
}

// The open loop's latency from each job's due time (wrk2's correction of coordinated omission):
// a server stopped with SIGSTOP for 1.5 s shows as 1.5 s of latency.
namespace {

constexpr auto stall = 1500ms;

std::vector<std::string> bench_args(const server_process& s, std::vector<std::string> extra) {
    std::vector<std::string> a = {
        "bench", "--server", s.address().to_string(), "--rate", "100", "--duration", "4", "--warmup", "0", "--timeout",
        "10",    "--json"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
}

// A short run of the same jobs first: the server builds its kernel variants for them (in the
// background, too) before the measured run.
void warm_up(const server_process& s, const std::vector<std::string>& extra) {
    std::vector<std::string> a = bench_args(s, extra);
    a.insert(a.end(), {"--duration", "1.5"});
    const run_result r = run_fflight(a);
    INFO(r);
    REQUIRE(r.status <= 1);
}

double ms_at(const json& report, const char* which, const char* percentile) {
    return report.at(which).at(percentile).get<double>();
}

}  // namespace

TEST_CASE("open-loop latency grows by the time a server stalls", "[client]") {
    const std::vector<std::string> small = {"--vertices", "500"};

    server_process s = server_process::start();
    warm_up(s, small);
    const json steady = bench_json(run_fflight(bench_args(s, small)));
    check_healthy_bench(steady);

    // The jobs keep going out while the server is stopped (they fit in the sockets' buffers),
    // and wait there.
    auto running = std::async(std::launch::async, [&] { return run_fflight(bench_args(s, small)); });
    std::this_thread::sleep_for(1s);
    s.signal(SIGSTOP);
    std::this_thread::sleep_for(stall);
    s.signal(SIGCONT);
    const json stalled = bench_json(running.get());
    check_healthy_bench(stalled);

    INFO("without a stall: " << steady.at("latency_ms").dump() << "\nwith a stall of " << stall.count()
                             << " ms: " << stalled.at("latency_ms").dump()
                             << "\nuncorrected: " << stalled.at("latency_uncorrected_ms").dump());
    CHECK(ms_at(steady, "latency_ms", "max") < 500.0);
    CHECK(ms_at(stalled, "latency_ms", "max") >= 0.8 * static_cast<double>(stall.count()));
    CHECK(ms_at(stalled, "latency_ms", "p99") >= 0.8 * static_cast<double>(stall.count()));
    CHECK(ms_at(stalled, "latency_ms", "p99") >= ms_at(stalled, "latency_uncorrected_ms", "p99"));
    CHECK(stalled.at("jobs") == 400);  // every job due was sent and answered
    CHECK(steady.at("jobs") == 400);
}

TEST_CASE("open-loop latency is corrected for the jobs a stalled server keeps from being sent", "[client]") {
    // A job whose send starts while the server is stopped carries the whole stall in both
    // measures, and the sockets take several MB before a send blocks (up to net.ipv4.tcp_wmem's
    // limit on the client's side and tcp_rmem's on the server's): with jobs of 100k vertices
    // (2.4 MB), a few, against 40 for the top 10% of 400 jobs. The jobs due after those wait in
    // the client, and only the latency from each job's due time sees how long they waited.
    const std::vector<std::string> big = {"--connections", "1",      "--vertices", "100000", "--lights",   "1",
                                          "--format",      "unorm8", "--rate",     "50",     "--duration", "8"};
    server_process s = server_process::start();
    warm_up(s, big);
    // The stall begins once the bench is sending (a few of its jobs answered), not when its
    // process is launched: under a sanitizer a loaded machine takes most of a second to start
    // it, and a stall begun earlier would be partly over before its first job was due.
    const double before = server_jobs(s);
    auto running = std::async(std::launch::async, [&] { return run_fflight(bench_args(s, big)); });
    const auto give_up = std::chrono::steady_clock::now() + 5s;
    while (server_jobs(s) < before + 5.0 && std::chrono::steady_clock::now() < give_up)
        std::this_thread::sleep_for(20ms);
    REQUIRE(server_jobs(s) >= before + 5.0);
    s.signal(SIGSTOP);
    std::this_thread::sleep_for(stall);
    s.signal(SIGCONT);
    const run_result r = running.get();
    INFO(r);
    // The jobs the stopped server kept from being sent went out late: the run says it fell behind.
    CHECK(r.status == 1);
    CHECK(contains(r.err, "fell behind its rate"));
    json report;
    REQUIRE_NOTHROW(report = json::parse(r.out));
    check_healthy_bench(report);

    INFO("corrected: " << report.at("latency_ms").dump()
                       << "\nuncorrected: " << report.at("latency_uncorrected_ms").dump());
    const double stall_ms = static_cast<double>(stall.count());
    CHECK(ms_at(report, "latency_ms", "max") >= 0.8 * stall_ms);
    CHECK(ms_at(report, "latency_ms", "p99") >= 0.8 * stall_ms);
    // The p99s differ only where fewer than 4 jobs fit in the sockets' buffers: a host whose
    // tcp_rmem lets a socket grow to 32 MB holds over a dozen, and both p99s are then the stall.
    CHECK(ms_at(report, "latency_ms", "p99") >= ms_at(report, "latency_uncorrected_ms", "p99"));
    CHECK(ms_at(report, "latency_ms", "p90") > ms_at(report, "latency_uncorrected_ms", "p90"));
    CHECK(ms_at(report, "latency_ms", "mean") > ms_at(report, "latency_uncorrected_ms", "mean"));
    CHECK(report.at("jobs") == 400);
}

// ---- usage ------------------------------------------------------------------------------------

TEST_CASE("fflight usage errors exit 2 naming the culprit; --help exits 0", "[client]") {
    const run_result unknown = run_fflight({"frobnicate"});
    INFO(unknown);
    CHECK(unknown.status == 2);
    CHECK(contains(unknown.err, "frobnicate"));

    const run_result none = run_fflight({});
    CHECK(none.status == 2);
    CHECK(contains(none.err, "usage: fflight"));

    const run_result help = run_fflight({"--help"});
    CHECK(help.status == 0);
    CHECK(contains(help.out, "bench"));

    for (const std::string command : {"light", "verify", "bench", "health"}) {
        const run_result bad = run_fflight({command, "--frobnicate", "1"});
        INFO(bad);
        CHECK(bad.status == 2);
        CHECK(contains(bad.err, "--frobnicate"));

        const run_result missing = run_fflight({command, "--server"});
        INFO(missing);
        CHECK(missing.status == 2);
        CHECK(contains(missing.err, "--server"));

        const run_result h = run_fflight({command, "--help"});
        INFO(h);
        CHECK(h.status == 0);
        CHECK(contains(h.out, "usage: fflight " + command));
        CHECK(contains(h.out, "--server"));
    }

    const run_result number = run_fflight({"bench", "--duration", "soon"});
    INFO(number);
    CHECK(number.status == 2);
    CHECK(contains(number.err, "--duration"));

    const run_result both = run_fflight({"bench", "--rate", "10", "--concurrency", "2"});
    INFO(both);
    CHECK(both.status == 2);
    CHECK(contains(both.err, "--rate"));
}

TEST_CASE("fflight bench and verify refuse zero, negative and conflicting arguments, naming them",
          "[client][usage_args]") {
    // Nothing listens at `nowhere`: an argument that slipped through would end in a connection error (exit 1).
    const std::string nowhere = "127.0.0.1:" + std::to_string(free_port());
    struct refusal {
        std::vector<std::string> args;
        std::vector<std::string> named;  // what the message must name
    };
    const std::vector<refusal> refusals = {
        {{"bench", "--duration", "0"}, {"--duration"}},
        {{"bench", "--duration", "-1"}, {"--duration"}},
        {{"bench", "--warmup", "-1"}, {"--warmup"}},
        {{"bench", "--requests", "0"}, {"--requests"}},
        {{"bench", "--requests", "-5"}, {"--requests"}},
        {{"bench", "--rate", "0"}, {"--rate"}},
        {{"bench", "--rate", "-10"}, {"--rate"}},
        {{"bench", "--rate", "inf"}, {"--rate"}},
        {{"bench", "--rate", "nan"}, {"--rate"}},
        {{"bench", "--concurrency", "0"}, {"--concurrency"}},
        {{"bench", "--rate", "10", "--connections", "0"}, {"--connections"}},
        {{"bench", "--vertices", "0"}, {"--vertices"}},
        {{"bench", "--timeout", "0"}, {"--timeout"}},
        {{"bench", "--warmup-requests", "-1"}, {"--warmup-requests"}},
        {{"bench", "--requests", "10", "--duration", "2"}, {"--requests", "--duration"}},
        {{"bench", "--warmup", "1", "--warmup-requests", "10"}, {"--warmup", "--warmup-requests"}},
        {{"bench", "--rate", "10", "--concurrency", "2"}, {"--rate", "--concurrency"}},
        {{"bench", "--connections", "4"}, {"--connections", "--concurrency"}},
        {{"bench", "--max-p99", "0"}, {"--max-p99"}},
        {{"bench", "--max-p99", "-1"}, {"--max-p99"}},
        {{"bench", "--max-p99", "soon"}, {"--max-p99"}},
        {{"bench", "--max-latency", "0:5"}, {"--max-latency"}},
        {{"bench", "--max-latency", "100.5:5"}, {"--max-latency"}},
        {{"bench", "--max-latency", "50:0"}, {"--max-latency"}},
        {{"bench", "--max-latency", "50"}, {"--max-latency"}},
        {{"bench", "--max-latency", "99:10,"}, {"--max-latency"}},
        {{"bench", "--max-error-rate", "1.5"}, {"--max-error-rate"}},
        {{"bench", "--max-error-rate", "-0.1"}, {"--max-error-rate"}},
        {{"bench", "--rate", "10", "--arrival", "uniform"}, {"--arrival"}},
        {{"bench", "--arrival", "poisson"}, {"--arrival", "--rate"}},
        {{"bench", "--seed", "3"}, {"--seed", "--rate"}},
        {{"bench", "--interval", "0"}, {"--interval"}},
        {{"bench", "--interval", "-1"}, {"--interval"}},
        {{"bench", "--rate", "10", "--arrival", "poisson", "--seed", "-1"}, {"--seed"}},
        {{"verify", "--jobs", "0"}, {"--jobs"}},
        {{"verify", "--vertices", "0"}, {"--vertices"}},
        {{"verify", "--timeout", "0"}, {"--timeout"}},
    };
    for (const auto& [args, named] : refusals) {
        std::vector<std::string> a = args;
        a.insert(a.end(), {"--server", nowhere});
        const run_result r = run_fflight(a, 30s);
        INFO(r);
        CHECK(r.status == 2);
        CHECK(r.out.empty());
        for (const auto& option : named) CHECK(contains(r.err, option));
    }
}

// ---- the server's limits, asked before a job is built ------------------------------------------

TEST_CASE("fflight bench, verify and light refuse a job over the server's info limits, with its numbers",
          "[client][limits]") {
    const std::uint64_t max_vertices = 1000, max_lights = 4;
    server_process s = server_process::start(
        {"--max-vertices", std::to_string(max_vertices), "--max-lights", std::to_string(max_lights)});
    const std::string server = s.address().to_string();
    const std::string over = std::to_string(2 * max_vertices);
    const auto check_refused = [&](const run_result& r, const std::vector<std::string>& parts) {
        INFO(r);
        CHECK_FALSE(r.timed_out);
        CHECK(r.status == 1);
        for (const auto& part : parts) CHECK(contains(r.err, part));
        CHECK(server_jobs(s) == 0);  // nothing was sent
    };
    const std::string vertex_limit = server + "'s limit of " + std::to_string(max_vertices) + " vertices per job";
    SECTION("bench --vertices") {
        check_refused(run_fflight({"bench", "--server", server, "--vertices", over, "--requests", "5", "--json"}, 60s),
                      {"--vertices " + over, vertex_limit, "info: max_vertices"});
    }
    SECTION("bench over two servers: the smallest limit of all, named by its server") {
        server_process roomy = server_process::start({"--max-vertices", std::to_string(10 * max_vertices)});
        check_refused(run_fflight({"bench", "--server", roomy.address().to_string() + "," + server, "--vertices", over,
                                   "--requests", "5"},
                                  60s),
                      {"--vertices " + over, vertex_limit});
        CHECK(server_jobs(roomy) == 0);
    }
    SECTION("bench --lights") {
        const std::string lights = std::to_string(max_lights + 1);
        check_refused(run_fflight({"bench", "--server", server, "--vertices", "100", "--lights", lights}, 60s),
                      {"--lights " + lights, server + "'s limit of " + std::to_string(max_lights) + " lights per job",
                       "info: max_lights"});
    }
    SECTION("bench --encoding json: the built request's size over the message limit") {
        // Within the vertex limit, and over the least bytes a request of that many vertices takes: only
        // the built request's size tells; a server whose limit is one byte short of it.
        const std::uint64_t vertices = max_vertices;
        const std::uint64_t bytes = client::request_template::make(benchmark_job(vertices, 8), false, "").bytes;
        server_process tight = server_process::start({"--max-message-bytes", std::to_string(bytes - 1)});
        const run_result r = run_fflight({"bench", "--server", tight.address().to_string(), "--vertices",
                                          std::to_string(vertices), "--encoding", "json", "--requests", "5"},
                                         60s);
        INFO(r);
        CHECK(r.status == 1);
        CHECK(contains(r.err, std::to_string(bytes) + " bytes a request, json"));
        CHECK(contains(r.err, tight.address().to_string() + "'s limit of " + std::to_string(bytes - 1) +
                                  " bytes per message (info: max_message_bytes)"));
        CHECK(server_jobs(tight) == 0);
    }
    SECTION("bench: a request clearly over the message limit is refused, estimated, before it is built") {
        server_process tight = server_process::start({"--max-message-bytes", "1M"});
        const std::uint64_t vertices = std::uint64_t{1} << 20;  // over 24 MiB in either encoding
        for (const std::string encoding : {"json", "binary"}) {
            const run_result r = run_fflight({"bench", "--server", tight.address().to_string(), "--vertices",
                                              std::to_string(vertices), "--encoding", encoding, "--requests", "5"},
                                             60s);
            INFO(r);
            CHECK(r.status == 1);
            CHECK(contains(r.err, "--vertices " + std::to_string(vertices) + " (about "));
            CHECK(contains(r.err, "bytes a request, " + encoding + ", estimated"));
            CHECK(contains(r.err, tight.address().to_string() + "'s limit of " + std::to_string(1 << 20) +
                                      " bytes per message (info: max_message_bytes)"));
        }
        CHECK(server_jobs(tight) == 0);
    }
    SECTION("verify --vertices") {
        check_refused(run_fflight({"verify", "--server", server, "--vertices", over, "--jobs", "2"}, 60s),
                      {"--vertices " + over, vertex_limit, "info: max_vertices"});
    }
    SECTION("verify keeps its random scenes within the server's lights") {
        const run_result r = run_fflight({"verify", "--server", server, "--vertices", "100", "--jobs", "12"}, 60s);
        INFO(r);
        CHECK(r.status == 0);
        CHECK(contains(r.out, "PASS"));
        std::istringstream lines(r.out);
        std::size_t jobs = 0;
        for (std::string line; std::getline(lines, line);) {
            const auto at = line.find(" lights");
            if (line.rfind("job ", 0) != 0 || at == std::string::npos) continue;
            const auto start = line.rfind(' ', at - 1) + 1;
            CHECK(std::stoull(line.substr(start, at - start)) <= max_lights);
            ++jobs;
        }
        CHECK(jobs == 12);
    }
    SECTION("light: the mesh file's vertices") {
        temp_dir dir("fflight_client");
        // A grid of (n+1)^2 vertices, over the limit.
        const int n = 40;
        std::string obj;
        for (int y = 0; y <= n; ++y)
            for (int x = 0; x <= n; ++x) obj += "v " + std::to_string(x) + " " + std::to_string(y) + " 0\n";
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                const int a = y * (n + 1) + x + 1, b = a + 1, c = a + n + 1, d = c + 1;
                obj += "f " + std::to_string(a) + " " + std::to_string(b) + " " + std::to_string(d) + "\nf " +
                       std::to_string(a) + " " + std::to_string(d) + " " + std::to_string(c) + "\n";
            }
        write_file(dir.file("grid.obj"), obj);
        const std::size_t vertices = client::load_mesh(dir.file("grid.obj")).vertex_count();
        REQUIRE(vertices > max_vertices);
        check_refused(run_fflight({"light", dir.file("grid.obj"), "--server", server, "-o", dir.file("grid.ply")}, 60s),
                      {dir.file("grid.obj") + " (" + std::to_string(vertices) + " vertices)", vertex_limit});
        CHECK_FALSE(fs::exists(dir.file("grid.ply")));
    }
    SECTION("light: the scene file's lights") {
        temp_dir dir("fflight_client");
        std::string lights;
        for (std::uint64_t k = 0; k <= max_lights; ++k) lights += std::string(k ? "," : "") + "{}";
        write_file(dir.file("many.json"), R"({"lights": [)" + lights + "]}");
        write_file(dir.file("cube.obj"), cube_obj());
        check_refused(run_fflight({"light", dir.file("cube.obj"), "--scene", dir.file("many.json"), "--server", server,
                                   "-o", dir.file("many.ply")},
                                  60s),
                      {dir.file("many.json") + " (" + std::to_string(max_lights + 1) + " lights)",
                       server + "'s limit of " + std::to_string(max_lights) + " lights per job"});
    }
}

// ---- errors the user can act on ------------------------------------------------------------

namespace {

// "LINE:COLUMN" of byte `offset`, counted independently of the client's line_column.
std::string position_of(const std::string& text, std::size_t offset) {
    const std::string before = text.substr(0, offset);
    const std::size_t line = static_cast<std::size_t>(std::count(before.begin(), before.end(), '\n')) + 1;
    const auto last_newline = before.rfind('\n');
    const std::size_t column = last_newline == std::string::npos ? offset + 1 : offset - last_newline;
    return std::to_string(line) + ":" + std::to_string(column);
}

}  // namespace

TEST_CASE("fflight light: a scene file's JSON syntax error gives its line and column", "[client][file_errors]") {
    temp_dir dir("fflight_client");
    write_file(dir.file("cube.obj"), cube_obj());
    // Each: the text up to the first wrong byte, and what follows it.
    const std::pair<std::string, std::string> cases[] = {
        {"{\n  \"lights\": [\n    {\"position\": [1, 2,", ", 3]}\n  ]\n}\n"},
        {"{\"material\": {\"front\": {\"shininess\": 20}}\n", ""},  // never closed: the end of the text
        {"{\n\t\"lights\": [{}]\n\t", "\"normalize\": true\n}"},    // a missing comma
        {"{\"lights\": [{\"spot_cutoff\": ", "1e999}]}"},           // beyond double's range
        {"", "]"},
    };
    for (const auto& [good, bad] : cases) {
        const std::string text = good + bad;
        write_file(dir.file("bad.json"), text);
        const std::string expected = dir.file("bad.json") + ":" + position_of(text, good.size()) + ": invalid JSON";
        // Refused while reading the scene: before any server is asked.
        const run_result r = run_fflight({"light", dir.file("cube.obj"), "--scene", dir.file("bad.json"), "--server",
                                          "127.0.0.1:" + std::to_string(free_port()), "-o", dir.file("bad.ply")});
        INFO(text << "\n" << r);
        CHECK(r.status == 1);
        CHECK(contains(r.err, expected));
        CHECK_FALSE(fs::exists(dir.file("bad.ply")));
    }
}

TEST_CASE("fflight: a file that cannot be read or written says why (the errno's text)", "[client][file_errors]") {
    temp_dir dir("fflight_client");
    write_file(dir.file("cube.obj"), cube_obj());
    const std::string enoent = std::strerror(ENOENT);
    const std::string nowhere = "127.0.0.1:" + std::to_string(free_port());
    SECTION("the scene file") {
        const run_result r = run_fflight({"light", dir.file("cube.obj"), "--scene", dir.file("nope.json"), "--server",
                                          nowhere, "-o", dir.file("out.ply")});
        INFO(r);
        CHECK(r.status == 1);
        CHECK(contains(r.err, "cannot read " + dir.file("nope.json") + ": " + enoent));
    }
    SECTION("the mesh file") {
        const run_result r = run_fflight({"light", dir.file("nope.obj"), "--server", nowhere, "-o", dir.file("o.ply")});
        INFO(r);
        CHECK(r.status == 1);
        CHECK(contains(r.err, "cannot read " + dir.file("nope.obj") + ": " + enoent));
    }
    SECTION("the token file, for every subcommand") {
        for (const std::string command : {"light", "verify", "bench", "health"}) {
            const run_result r = run_fflight({command, "--server", nowhere, "--token-file", dir.file("no-token")});
            INFO(r);
            CHECK(r.status == 2);
            CHECK(contains(r.err, "cannot read " + dir.file("no-token") + ": " + enoent));
        }
    }
    SECTION("the output files") {
        server_process s = server_process::start();
        const std::string missing_dir = dir.file("no/such/dir");
        const run_result ply = run_fflight(
            {"light", dir.file("cube.obj"), "--server", s.address().to_string(), "-o", missing_dir + "/lit.ply"});
        INFO(ply);
        CHECK(ply.status == 1);
        CHECK(contains(ply.err, "cannot write " + missing_dir + "/lit.ply: " + enoent));
        const run_result png = run_fflight({"light", dir.file("cube.obj"), "--server", s.address().to_string(), "-o",
                                            dir.file("lit.ply"), "--png", missing_dir + "/lit.png"});
        INFO(png);
        CHECK(png.status == 1);
        CHECK(contains(png.err, "cannot write " + missing_dir + "/lit.png: " + enoent));
    }
}

TEST_CASE("fflight health, light and verify take one --server: a list is a usage error naming it",
          "[client][one_server]") {
    const std::string list = "127.0.0.1:1,127.0.0.1:1";
    for (const std::string command : {"health", "light", "verify"}) {
        const run_result r = run_fflight({command, "--server", list});
        INFO(r);
        CHECK(r.status == 2);
        CHECK(contains(r.err, "--server"));
        CHECK(contains(r.err, "'" + list + "'"));
        CHECK(contains(r.err, "not a list"));
        CHECK(r.out.empty());  // no mangled address printed
    }
}

TEST_CASE("fflight light prints the server's refusal as bench does: code, field and message",
          "[client][light_refused]") {
    temp_dir dir("fflight_client");
    const std::string token_file = dir.file("token");
    write_file(token_file, "light-token-0123456789abcdef\n");
    server_process s = server_process::start({"--token-file", token_file});
    write_file(dir.file("cube.obj"), cube_obj());
    const run_result r =
        run_fflight({"light", dir.file("cube.obj"), "--server", s.address().to_string(), "-o", dir.file("lit.ply")});
    INFO(r);
    CHECK(r.status == 1);
    // The info asked first is refused too: its limits are not checked, and the note says why.
    CHECK(contains(r.err, "limits of " + s.address().to_string() +
                              " not checked: it answered info with unauthorized: token: this server requires a token"));
    CHECK(contains(r.err,
                   s.address().to_string() + " refused the job: unauthorized: token: this server requires a token"));
    CHECK_FALSE(fs::exists(dir.file("lit.ply")));
}
