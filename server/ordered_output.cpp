// ordered_output: answers held in a map by request number until their turn.
#include "ordered_output.hpp"

#include <cstdio>

#include "fflight/job_codec.hpp"
#include "session.hpp"

namespace fflight::server {

std::uint64_t ordered_output::admit() {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] { return next_ - written_ < max_; });
    return next_++;
}

void ordered_output::answer(std::uint64_t seq, wire_encoding encoding, response&& r,
                            std::chrono::steady_clock::time_point received) {
    record_response(counters_, r, std::chrono::duration<double>(std::chrono::steady_clock::now() - received).count());
    std::string bytes;
    if (encoding == wire_encoding::json) {
        bytes = encode_json_response(r);
    } else {
        const binary_message m = encode_binary_response(r);
        bytes = m.head;
        for (const auto& s : m.sections) bytes.append(reinterpret_cast<const char*>(s.data()), s.size());
    }
    std::lock_guard lock(mutex_);
    ready_.emplace(seq, std::move(bytes));
    while (!ready_.empty() && ready_.begin()->first == written_) {
        const std::string& out = ready_.begin()->second;
        std::fwrite(out.data(), 1, out.size(), stdout);
        counters_.add_bytes_out(out.size());
        ready_.erase(ready_.begin());
        ++written_;
    }
    std::fflush(stdout);
    changed_.notify_all();
}

void ordered_output::wait_until_done() {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] { return written_ == next_; });
}

}  // namespace fflight::server
