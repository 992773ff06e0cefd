// What the fflight client's end-to-end tests (test_client_*.cpp) share: running the fflight binary
// as a child process, the files they light, a listener that is not fflightd, and the checks of a
// bench report.
#pragma once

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

using namespace fflight;
using namespace std::chrono_literals;
using client::arrival_schedule;
using client::histogram;
using fflight::test::temp_dir;
using fflight::test::write_file;
using test::server_process;
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace client_test {

// ---- running the fflight binary -----------------------------------------------------------

struct run_result {
    int status = -1;  // the exit status, or 128 + the signal
    bool timed_out = false;
    std::string out, err;
    std::string command;
};

std::ostream& operator<<(std::ostream& os, const run_result& r);

std::string fflight_path();

// Runs `exe args...` with stdin from /dev/null, capturing stdout and stderr; killed after
// `timeout`.
run_result run_program(const std::string& exe, const std::vector<std::string>& args, std::chrono::milliseconds timeout);

run_result run_fflight(const std::vector<std::string>& args, std::chrono::milliseconds timeout = 90s);

bool contains(const std::string& text, const std::string& part);

// ---- files --------------------------------------------------------------------------------

// The 2×2×2 cube around the origin with a normal per face, faces counter-clockwise from outside.
std::string cube_obj();

bool has_png_signature(const std::string& path);

// The lit colors of a PLY written by `fflight light`: one per vertex, each channel a whole
// number of 255ths in [0, 1], and not all the same.
void check_lit_ply(const client::triangle_mesh& lit, std::size_t vertices);

// A port on 127.0.0.1 that nothing listens on (bound, then released).
std::uint16_t free_port();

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

json bench_json(const run_result& r);

// The same for an open loop whose counts, not its timing, a test checks: a machine slowed down
// (sanitizers, other tests beside it) may send some jobs late, which makes the run exit 1 saying
// "fell behind its rate" and nothing else.
json open_loop_json(const run_result& r);

void check_latency_order(const json& latency);

// A healthy run: jobs done, nothing failed, the percentiles in order.
void check_healthy_bench(const json& report);

double server_jobs(const server_process& s);

}  // namespace client_test

using namespace client_test;
