// What the fflight client's end-to-end tests share (client_test_support.hpp).
#include "client_test_support.hpp"

extern char** environ;

namespace client_test {

// ---- running the fflight binary -----------------------------------------------------------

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

run_result run_fflight(const std::vector<std::string>& args, std::chrono::milliseconds timeout) {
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

}  // namespace client_test
