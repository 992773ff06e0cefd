// Standard input, buffered for the frame reader (`fflightd --stdio`): what
// is unread, reads until a step's bytes are there, a frame's sections taken
// straight into their buffers, refused bytes skipped. Counts bytes_in.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "metrics.hpp"

namespace fflight::server {

class stdin_buffer {
  public:
    explicit stdin_buffer(metrics& counters) : counters_(counters) {}

    std::string_view unread() const { return std::string_view(buffer_).substr(begin_); }
    bool at_end() const { return ended_; }
    void consume(std::size_t n) { begin_ += n; }

    // Reads until `bytes` are unread or the input ends.
    void fill(std::size_t bytes);
    // Takes `dst.size()` bytes into `dst` (a binary frame's section); false if the input ends first.
    bool take(std::span<std::byte> dst);
    // Drops `bytes` bytes; false if the input ends first.
    bool skip(std::uint64_t bytes);

  private:
    metrics& counters_;
    std::string buffer_;
    std::size_t begin_ = 0;
    bool ended_ = false;
};

}  // namespace fflight::server
