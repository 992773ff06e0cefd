#include "progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace fflight::client {

bool progress_bar::stderr_is_terminal() { return ::isatty(2) == 1; }

std::string human_bytes(double bytes) {
    const char* units[] = {"B", "kB", "MB", "GB"};
    int u = 0;
    while (bytes >= 1000.0 && u < 3) {
        bytes /= 1000.0;
        ++u;
    }
    char buf[32];
    std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.1f %s", bytes, units[u]);
    return buf;
}

progress_bar::progress_bar(std::string label, bool enabled) : label_(std::move(label)), enabled_(enabled) {}

progress_bar::~progress_bar() { finish(); }

void progress_bar::update(std::size_t done, std::size_t total) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (drawn_ && now - last_ < std::chrono::milliseconds(100) && done != total) return;
    last_ = now;
    drawn_ = true;
    if (total == 0) {
        std::fprintf(stderr, "\r%-10s %s", label_.c_str(), human_bytes(static_cast<double>(done)).c_str());
    } else {
        const int width = 30;
        const double f = static_cast<double>(done) / static_cast<double>(total);
        const int filled = static_cast<int>(f * width);
        std::string bar(static_cast<std::size_t>(filled), '#');
        bar.resize(width, '.');
        std::fprintf(stderr, "\r%-10s [%s] %3d%% %s", label_.c_str(), bar.c_str(), static_cast<int>(f * 100),
                     human_bytes(static_cast<double>(total)).c_str());
    }
    std::fflush(stderr);
}

void progress_bar::finish() {
    if (enabled_ && drawn_) {
        std::fputs("\r\033[K", stderr);
        std::fflush(stderr);
    }
    drawn_ = false;
}

}  // namespace fflight::client
