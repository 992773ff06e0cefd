#include "server_process.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace fflight::test {

namespace {
std::string binary_path() {
    const char* p = std::getenv("FFLIGHTD");
    if (!p || !*p) throw std::runtime_error("set FFLIGHTD to the fflightd binary (ctest does)");
    return p;
}
}  // namespace

server_process server_process::start(std::vector<std::string> args, std::chrono::seconds timeout) {
    static std::atomic<int> counter{0};
    bool has_listen = false;
    for (const auto& a : args) has_listen |= a.rfind("--listen", 0) == 0;
    if (!has_listen) {
        args.insert(args.begin(), "127.0.0.1:0");
        args.insert(args.begin(), "--listen");
    }
    // The tests count answers, never durations: --max-queue-time refuses by
    // the devices' measured rate (5-15x slower under the sanitizers), so it is
    // off unless a test sets it.
    bool has_queue_time = false;
    for (const auto& a : args) has_queue_time |= a.rfind("--max-queue-time", 0) == 0;
    if (!has_queue_time) {
        args.insert(args.begin(), "0");
        args.insert(args.begin(), "--max-queue-time");
    }
    const std::string exe = binary_path();
    server_process s;
    s.log_path_ = "/tmp/fflightd-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + ".log";

    int out[2];
    if (::pipe2(out, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
    const pid_t pid = ::fork();
    if (pid < 0) throw std::runtime_error("fork failed");
    if (pid == 0) {
        ::dup2(out[1], 1);
        const int log = ::open(s.log_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (log >= 0) ::dup2(log, 2);
        std::vector<char*> argv;
        argv.push_back(const_cast<char*>(exe.c_str()));
        for (auto& a : args) argv.push_back(a.data());
        argv.push_back(nullptr);
        ::execv(exe.c_str(), argv.data());
        _exit(127);
    }
    ::close(out[1]);
    s.pid_ = pid;

    // Read stdout until "listening on HOST:PORT".
    std::string text;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (text.find('\n') == std::string::npos) {
        const auto left =
            std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
        pollfd p{out[0], POLLIN, 0};
        if (left.count() <= 0 || ::poll(&p, 1, static_cast<int>(left.count())) <= 0) {
            ::close(out[0]);
            throw std::runtime_error("fflightd did not start listening in time; its log:\n" + s.log());
        }
        char buf[256];
        const ssize_t n = ::read(out[0], buf, sizeof buf);
        if (n <= 0) {
            ::close(out[0]);
            throw std::runtime_error("fflightd exited before listening; its log:\n" + s.log());
        }
        text.append(buf, static_cast<std::size_t>(n));
    }
    ::close(out[0]);
    const std::string prefix = "listening on ";
    const auto at = text.find(prefix);
    if (at == std::string::npos) throw std::runtime_error("unexpected first line from fflightd: " + text);
    s.address_ =
        client::server_address::parse(text.substr(at + prefix.size(), text.find('\n', at) - at - prefix.size()));
    return s;
}

server_process::server_process(server_process&& other) noexcept
    : pid_(std::exchange(other.pid_, -1)),
      address_(other.address_),
      log_path_(std::move(other.log_path_)),
      exited_(other.exited_) {}

server_process::~server_process() {
    if (pid_ > 0 && !exited_) {
        ::kill(pid_, SIGKILL);
        int status = 0;
        ::waitpid(pid_, &status, 0);
    }
    // FFLIGHT_KEEP_LOGS keeps the server's log for a post-mortem.
    if (!log_path_.empty() && !std::getenv("FFLIGHT_KEEP_LOGS")) ::unlink(log_path_.c_str());
}

void server_process::signal(int sig) const { ::kill(pid_, sig); }

int server_process::wait(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
        int status = 0;
        const pid_t r = ::waitpid(pid_, &status, WNOHANG);
        if (r == pid_) {
            exited_ = true;
            return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        }
        if (std::chrono::steady_clock::now() >= deadline) throw std::runtime_error("fflightd did not exit in time");
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
}

std::string server_process::log() const {
    std::ifstream f(log_path_);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

client::connection server_process::connect() const {
    return client::connection::open(address_, std::chrono::seconds(10));
}

}  // namespace fflight::test
