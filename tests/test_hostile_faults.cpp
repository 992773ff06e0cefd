// The fault tests, against a real fflightd on 127.0.0.1: SIGTERM under load
// (every accepted job answered, then exit 0), OpenCL missing or a kernel that
// does not build (or builds wrong) at start, and jobs too big for memory.
// Clients that vanish mid-job are in test_hostile_input.cpp, on the
// battery's server.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <future>
#include <iostream>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "fflight/request_handler.hpp"
#include "test_hostile_support.hpp"

using namespace fflight;
using namespace fflight::test;
using namespace fflight::hostile_test;
using namespace std::chrono_literals;

namespace {

// ---- running fflightd to see it refuse to start -------------------------

struct run_result {
    int status = -1;  // exit status, or 128 + signal
    std::string out, err;
};

std::string read_file(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

// Runs $FFLIGHTD with `args` and the environment changed by `env` (an empty
// value unsets), to its exit (killed after `timeout`).
run_result run_fflightd(std::vector<std::string> args, const std::map<std::string, std::string>& env,
                        std::chrono::seconds timeout = 120s) {
    const char* exe = std::getenv("FFLIGHTD");
    REQUIRE(exe != nullptr);
    static std::atomic<int> counter{0};
    const std::string base = "/tmp/fflight-hostile-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
    const std::string out_path = base + ".out", err_path = base + ".err";
    const pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
        for (const auto& [name, value] : env) {
            if (value.empty())
                ::unsetenv(name.c_str());
            else
                ::setenv(name.c_str(), value.c_str(), 1);
        }
        std::FILE* out = std::freopen(out_path.c_str(), "w", stdout);
        std::FILE* err = std::freopen(err_path.c_str(), "w", stderr);
        if (!out || !err) _exit(126);
        std::vector<char*> argv{const_cast<char*>(exe)};
        for (auto& a : args) argv.push_back(a.data());
        argv.push_back(nullptr);
        ::execv(exe, argv.data());
        _exit(127);
    }
    run_result r;
    const auto deadline = clock_type::now() + timeout;
    for (;;) {
        int status = 0;
        if (::waitpid(pid, &status, WNOHANG) == pid) {
            r.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
            break;
        }
        if (clock_type::now() >= deadline) {
            ::kill(pid, SIGKILL);
            ::waitpid(pid, &status, 0);
            r.status = -1;
            break;
        }
        std::this_thread::sleep_for(20ms);
    }
    r.out = read_file(out_path);
    r.err = read_file(err_path);
    ::unlink(out_path.c_str());
    ::unlink(err_path.c_str());
    return r;
}

std::filesystem::path kernel_source_dir() {
    const char* t = std::getenv("FFLIGHT_TEST_SOURCE_DIR");
    REQUIRE(t != nullptr);  // ctest sets it
    return std::filesystem::path(t) / ".." / "kernels";
}

void write_file(const std::filesystem::path& p, const std::string& text) {
    std::ofstream f(p, std::ios::binary);
    f << text;
}

}  // namespace

TEST_CASE("SIGTERM under load: every accepted job is answered correctly, then exit 0", "[faults]") {
    server_process s = server_process::start({"--grace-period", "60", "--log-requests"});
    constexpr int clients = 8, depth = 3, jobs_per_client = 4;
    // Each client cycles through a few jobs whose reference colors are known.
    struct known {
        job j;
        lit_colors expected;
    };
    std::vector<std::vector<known>> work(clients);
    for (int t = 0; t < clients; ++t) {
        for (int k = 0; k < jobs_per_client; ++k) {
            known w;
            w.j = make_job(base_seed + 500 + static_cast<std::uint64_t>(t * jobs_per_client + k), 10000);
            w.expected = run_reference(w.j);
            work[t].push_back(std::move(w));
        }
    }
    std::atomic<long long> signalled_ns{std::numeric_limits<long long>::max()};
    auto now_ns = [] {
        return std::chrono::duration_cast<std::chrono::nanoseconds>(clock_type::now().time_since_epoch()).count();
    };
    std::atomic<int> wrong{0}, other{0}, ok_after_signal{0}, ok_total{0}, unavailable{0}, lost_before_signal{0},
        lost_after_signal{0}, timeouts{0};
    std::mutex report;
    std::vector<std::string> lost;  // ids never answered
    std::vector<std::thread> threads;
    for (int t = 0; t < clients; ++t) {
        threads.emplace_back([&, t] {
            connection c = s.connect();
            std::map<std::string, std::pair<int, long long>> outstanding;  // id -> (job, sent at)
            std::uint64_t next = 0;
            bool stop = false;
            auto send_one = [&] {
                const int k = static_cast<int>(next % jobs_per_client);
                const std::string id = std::to_string(t * 1000000 + static_cast<int>(next++));
                // Sent when the last byte has left: a request still on its way
                // at the signal may meet a closed connection.
                outstanding[id] = {k, std::numeric_limits<long long>::max()};
                const job& j = work[t][static_cast<std::size_t>(k)].j;
                if (next % 2)
                    c.send(encode_binary_request(id, j), io_timeout);
                else
                    c.send(encode_json_request(id, j), io_timeout);
                outstanding[id].second = now_ns();
            };
            try {
                for (int d = 0; d < depth; ++d) send_one();
                for (;;) {
                    response r;
                    try {
                        r = c.receive(io_timeout);
                    } catch (const std::exception& e) {
                        if (std::string(e.what()).find("timed out") != std::string::npos ||
                            std::string(e.what()).find("timeout") != std::string::npos) {
                            ++timeouts;
                            std::lock_guard lock(report);
                            std::cout << "client " << t << ": " << e.what() << "\n";
                        }
                        break;  // the server closed the connection
                    }
                    const auto it = outstanding.find(r.id);
                    if (it == outstanding.end()) {
                        ++other;
                        continue;
                    }
                    const known& w = work[t][static_cast<std::size_t>(it->second.first)];
                    outstanding.erase(it);
                    if (r.ok) {
                        ++ok_total;
                        if (now_ns() > signalled_ns.load()) ++ok_after_signal;
                        if (!r.colors ||
                            !compare_to_reference(w.j, w.expected, *r.colors, color_tolerance).within(color_tolerance))
                            ++wrong;
                    } else if (r.code == error_code::unavailable) {
                        ++unavailable;
                        stop = true;  // the server is draining: send no more
                    } else {
                        ++other;
                        std::lock_guard lock(report);
                        std::cout << "client " << t << ": " << describe(r) << "\n";
                    }
                    if (!stop) {
                        try {
                            send_one();
                        } catch (const std::exception&) {
                            // A send into a closed connection: that request is among the
                            // outstanding; what the server wrote before may still be read.
                            stop = true;
                        }
                    }
                }
            } catch (const std::exception&) {
                // A send into a closed connection: that request is among the outstanding.
            }
            std::lock_guard lock(report);
            for (const auto& [id, sent] : outstanding) {
                lost.push_back(id);
                if (sent.second < signalled_ns.load()) {
                    ++lost_before_signal;
                    std::cout << "client " << t << ": request " << id << ", sent "
                              << static_cast<double>(signalled_ns.load() - sent.second) / 1e6
                              << " ms before the signal, never answered\n";
                } else {
                    ++lost_after_signal;
                }
            }
        });
    }
    std::this_thread::sleep_for(2s);
    signalled_ns = now_ns();
    s.signal(SIGTERM);
    for (auto& t : threads) t.join();
    const int status = s.wait(90s);
    std::cout << "SIGTERM under load: " << ok_total.load() << " jobs answered ok (" << ok_after_signal.load()
              << " after the signal), " << unavailable.load() << " unavailable, " << lost_after_signal.load()
              << " sent after the signal and never read\n";
    const std::string log = s.log();
    INFO("fflightd's log:\n" << log);
    CHECK(status == 0);
    CHECK(wrong.load() == 0);
    CHECK(other.load() == 0);
    CHECK(timeouts.load() == 0);
    CHECK(lost_before_signal.load() == 0);
    CHECK(ok_after_signal.load() > 0);  // the jobs in flight at the signal were finished
    CHECK(log.find("drained: every accepted request is answered") != std::string::npos);
    // What the server answered (--log-requests) reached its client: a request
    // never answered is one the server never read.
    int answered_but_lost = 0;
    for (const std::string& id : lost) {
        const auto at = log.find(" id=" + id + " ");
        if (at != std::string::npos) {
            ++answered_but_lost;
            const auto begin = log.rfind('\n', at), end = log.find('\n', at);
            std::cout << "request " << id << " was answered by the server, but the answer was lost: "
                      << log.substr(begin == std::string::npos ? 0 : begin + 1,
                                    end == std::string::npos ? std::string::npos : end - begin - 1)
                      << "\n";
        }
    }
    CHECK(answered_but_lost == 0);
}

TEST_CASE("OpenCL unavailable at start: a clear message and a non-zero exit, no silent fallback", "[faults]") {
    const fflight::test::temp_dir no_icd("fflight-hostile-no-icd");
    const std::filesystem::path& empty = no_icd.path;
    const run_result r =
        run_fflightd({"--listen", "127.0.0.1:0"}, {{"OCL_ICD_VENDORS", empty.string()}, {"OCL_ICD_FILENAMES", ""}});
    INFO("stderr: " << r.err << "\nstdout: " << r.out);
    CHECK(r.status == 1);
    CHECK(r.err.find("cannot use OpenCL") != std::string::npos);
    CHECK(r.err.find("no OpenCL platform") != std::string::npos);
    CHECK(r.err.find("--device reference") != std::string::npos);
    CHECK(r.out.find("listening") == std::string::npos);
}

TEST_CASE("a kernel that fails to build, or is missing: the compiler's message and a non-zero exit", "[faults]") {
    const auto src = kernel_source_dir();
    // Every source of the program (kernels/CMakeLists.txt lists them), copied as it is unless a section changes it.
    std::map<std::string, std::string> sources;
    for (const auto& entry : std::filesystem::directory_iterator(src)) {
        const auto ext = entry.path().extension();
        if (ext == ".cl" || ext == ".h") sources[entry.path().filename().string()] = read_file(entry.path().string());
    }
    REQUIRE(sources.count("layout.h") == 1);
    REQUIRE(sources.count("lighting.cl") == 1);
    const std::string layout = sources.at("layout.h"), lighting = sources.at("lighting.cl");
    REQUIRE(lighting.find("__kernel void light_vertices(") != std::string::npos);
    const fflight::test::temp_dir kernels("fflight-hostile-kernels");
    const std::filesystem::path& dir = kernels.path;
    for (const auto& [name, text] : sources) {
        if (name != "layout.h" && name != "lighting.cl") write_file(dir / name, text);
    }
    SECTION("a syntax error") {
        std::string broken = lighting;
        broken.replace(broken.find("__kernel void light_vertices("), 29,
                       "__kernel void light_vertices(undeclared_type_on_purpose t, ");
        write_file(dir / "layout.h", layout);
        write_file(dir / "lighting.cl", broken);
        const run_result r = run_fflightd({"--listen", "127.0.0.1:0"}, {{"FFLIGHT_KERNEL_DIR", dir.string()}});
        INFO("stderr: " << r.err);
        CHECK(r.status == 1);
        CHECK(r.err.find("cannot build the OpenCL kernels") != std::string::npos);
        CHECK(r.err.find("undeclared_type_on_purpose") != std::string::npos);  // the build log
        CHECK(r.out.find("listening") == std::string::npos);
    }
    SECTION("a missing file") {
        write_file(dir / "layout.h", layout);
        const run_result r = run_fflightd({"--listen", "127.0.0.1:0"}, {{"FFLIGHT_KERNEL_DIR", dir.string()}});
        INFO("stderr: " << r.err);
        CHECK(r.status == 1);
        CHECK(r.err.find("lighting.cl") != std::string::npos);
        CHECK(r.err.find("cannot read") != std::string::npos);
        CHECK(r.out.find("listening") == std::string::npos);
    }
    SECTION("a kernel that builds but computes wrong colors: the warm-up refuses to serve") {
        // fmax(a, b) -> a: every clamp at 0 (n·VP, n·h, the spot cosine) gone.
        write_file(dir / "layout.h", layout + "\n#define fmax(a, b) (a)\n");
        write_file(dir / "lighting.cl", lighting);
        const run_result r = run_fflightd({"--listen", "127.0.0.1:0"}, {{"FFLIGHT_KERNEL_DIR", dir.string()}});
        INFO("stderr: " << r.err);
        CHECK(r.status == 1);
        CHECK(r.err.find("disagrees with the CPU reference") != std::string::npos);
        CHECK(r.out.find("listening") == std::string::npos);
    }
}

TEST_CASE("a job too big for memory is too_large, not a crash", "[faults]") {
    SECTION("a binary frame within the limits whose mesh cannot be allocated") {
        // Limits raised past the address space: 2^46 vertices are 768 TiB of positions.
        server_process s = server_process::start({"--max-vertices", "65536G", "--max-message-bytes", "4194304G",
                                                  "--max-receive-bytes", "4194304G", "--read-timeout", "2"});
        connection c = s.connect();
        const std::uint64_t bytes = std::uint64_t{12} << 46;
        c.send(binary::encode_head(
                   {sec(binary::section_kind::positions, bytes), sec(binary::section_kind::normals, bytes)},
                   R"({"id":"huge"})"),
               io_timeout);
        const response r = c.receive(10s);
        INFO("answer: " << describe(r));
        CHECK(r.code == error_code::too_large);
        CHECK(r.id == "\"huge\"");
        CHECK(r.message.find("memory") != std::string::npos);
        CHECK(wait_closed(c.native_handle(), 8s));  // the payload never comes
        good_job_on_new_connection(s);
        CHECK(alive(s.pid()));
    }
    SECTION("a launch that runs out of memory answers too_large") {
        // The backend's allocations are the other place memory runs out.
        struct out_of_memory : compute_backend {
            device_description d{"out of memory", "test:oom", 1, 1};
            std::size_t device_count() const override { return 1; }
            const device_description& device(std::size_t) const override { return d; }
            unsigned batch_key(const job&) const override { return 0; }
            using compute_backend::run;
            void run(std::size_t, std::span<const work_item>) override { throw std::bad_alloc(); }
        };
        dispatcher d(std::make_unique<out_of_memory>());
        request_handler h(d, decode_limits{}, server_info{});
        h.set_state(service_state::ready);
        std::promise<response> answer;
        h.handle_json(R"({"id":5,"lights":[{}],)" + M + "}", {}, [&](response&& r) { answer.set_value(std::move(r)); });
        auto f = answer.get_future();
        REQUIRE(f.wait_for(10s) == std::future_status::ready);
        const response r = f.get();
        INFO("answer: " << describe(r));
        CHECK(r.code == error_code::too_large);
        CHECK(r.id == "5");
        CHECK(r.message.find("memory") != std::string::npos);
    }
}
