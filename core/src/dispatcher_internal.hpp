// What the dispatcher's two files share.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <exception>

#include "fflight/dispatcher.hpp"
#include "fflight/error.hpp"

namespace fflight {

// What a worker took: a batch of small jobs (out of the queue) or one slice
// of a large job (left in its level, running), and the jobs that expired.
struct dispatcher::work {
    entry_list batch;
    entry* slice = nullptr;
    entry_list* level = nullptr;
    entry_list::iterator at;
    std::size_t first = 0, count = 0;
    entry_list finished;
};

inline std::uint64_t elapsed_us(std::chrono::steady_clock::duration d) {
    return static_cast<std::uint64_t>(
        std::max<std::int64_t>(0, std::chrono::duration_cast<std::chrono::microseconds>(d).count()));
}

inline std::exception_ptr cancelled_error() {
    return std::make_exception_ptr(error(error_code::unavailable, "", "cancelled: its client is gone"));
}

}  // namespace fflight
