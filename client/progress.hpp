// A one-line progress bar on standard error, drawn only when it is a
// terminal (quiet in pipelines and logs) and at most ten times a second.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>

namespace fflight::client {

class progress_bar {
  public:
    explicit progress_bar(std::string label, bool enabled);
    ~progress_bar();
    // `total` 0: unknown, bytes only.
    void update(std::size_t done, std::size_t total);
    void finish();

    static bool stderr_is_terminal();

  private:
    std::string label_;
    bool enabled_;
    bool drawn_ = false;
    std::chrono::steady_clock::time_point last_{};
};

std::string human_bytes(double bytes);

}  // namespace fflight::client
