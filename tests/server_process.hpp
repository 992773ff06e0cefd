// A real fflightd started by a test: on 127.0.0.1 with port 0, its
// "listening on" line read to learn the port, stderr kept in a file, and
// killed when the test is done with it.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include <sys/types.h>

#include "connection.hpp"

namespace fflight::test {

class server_process {
  public:
    // Starts $FFLIGHTD with `args` (plus --listen 127.0.0.1:0 unless
    // `args` has --listen) and waits until it listens.
    static server_process start(std::vector<std::string> args = {},
                                std::chrono::seconds timeout = std::chrono::seconds(60));

    server_process(server_process&& other) noexcept;
    server_process& operator=(server_process&&) = delete;
    ~server_process();

    const client::server_address& address() const { return address_; }
    pid_t pid() const { return pid_; }
    void signal(int sig) const;
    // The exit status (or 128 + signal); throws on timeout.
    int wait(std::chrono::milliseconds timeout);
    std::string log() const;  // what it wrote to stderr
    client::connection connect() const;

  private:
    server_process() = default;
    pid_t pid_ = -1;
    client::server_address address_;
    std::string log_path_;
    bool exited_ = false;
};

}  // namespace fflight::test
