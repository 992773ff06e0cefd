// stdin_buffer: reading standard input with read(2), compacting as it goes.
#include "stdin_buffer.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <unistd.h>

namespace fflight::server {

void stdin_buffer::fill(std::size_t bytes) {
    if (begin_ > 0 && (begin_ == buffer_.size() || begin_ >= buffer_.size() / 2)) {
        buffer_.erase(0, begin_);
        begin_ = 0;
    }
    char chunk[65536];
    while (!ended_ && buffer_.size() - begin_ < bytes) {
        const ssize_t n = ::read(STDIN_FILENO, chunk, sizeof chunk);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            ended_ = true;
            break;
        }
        buffer_.append(chunk, static_cast<std::size_t>(n));
        counters_.add_bytes_in(static_cast<std::size_t>(n));
    }
}

bool stdin_buffer::take(std::span<std::byte> dst) {
    fill(dst.size());
    if (unread().size() < dst.size()) return false;
    if (!dst.empty()) std::memcpy(dst.data(), buffer_.data() + begin_, dst.size());
    begin_ += dst.size();
    return true;
}

bool stdin_buffer::skip(std::uint64_t bytes) {
    while (bytes > 0) {
        fill(1);
        if (unread().empty()) return false;
        const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(bytes, unread().size()));
        begin_ += n;
        bytes -= n;
    }
    return true;
}

}  // namespace fflight::server
