// read_buffer: growth within the receive budget, compaction, the hand-off of a
// big line's memory to its decoder.
#include "read_buffer.hpp"

#include <algorithm>
#include <cstring>

#include "fflight/job_codec.hpp"

namespace fflight::server {

read_buffer::read_buffer(std::size_t initial, receive_budget& budget)
    : initial_(initial), budget_(budget), memory_(initial + json_padding) {}

void read_buffer::consume(std::size_t n) {
    begin_ += n;
    if (begin_ == end_) begin_ = end_ = 0;
}

bool read_buffer::make_room(std::size_t bytes, std::size_t max_message_bytes) {
    const std::size_t cap = capacity();
    if (cap < bytes) {
        // Grow, keeping the unread bytes at the front, within the receive budget.
        const std::size_t grown = std::max(bytes, std::min(cap * 2, max_message_bytes));
        if (!lease_.grow_to(budget_, grown - initial_)) return false;
        host_buffer bigger(grown + json_padding);
        std::memcpy(bigger.data(), data() + begin_, end_ - begin_);
        end_ -= begin_;
        begin_ = 0;
        memory_ = std::move(bigger);
    } else if (cap - begin_ < bytes || end_ == cap) {
        std::memmove(data(), data() + begin_, end_ - begin_);
        end_ -= begin_;
        begin_ = 0;
    }
    return true;
}

std::size_t read_buffer::take(std::span<std::byte> dst) {
    const std::size_t n = std::min(dst.size(), size());
    if (n > 0) std::memcpy(dst.data(), data() + begin_, n);  // dst is null for an empty mesh's sections
    begin_ += n;
    if (begin_ == end_) begin_ = end_ = 0;  // the next read gets the whole buffer
    return n;
}

std::size_t read_buffer::drop(std::uint64_t bytes) {
    const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(bytes, size()));
    begin_ += n;
    if (n < bytes) begin_ = end_ = 0;
    return n;
}

// After each message: a buffer grown past the initial size goes back, with
// its share of the receive budget, as soon as what is unread fits the
// initial one (an idle connection holds no budget for bytes it is not
// receiving). Buffers come from a pool, so a regrowth is cheap.
void read_buffer::shrink() {
    if (memory_.size() <= initial_ + json_padding || size() > initial_) return;
    host_buffer small(initial_ + json_padding);
    std::memcpy(small.data(), data() + begin_, size());
    end_ -= begin_;
    begin_ = 0;
    memory_ = std::move(small);
    lease_.reset();
}

read_buffer::handed_off read_buffer::hand_off() {
    handed_off out{std::make_shared<host_buffer>(std::move(memory_)),
                   std::make_shared<budget_lease>(std::move(lease_))};
    const std::size_t rest = end_ - begin_;
    if (rest > initial_) (void)lease_.grow_to(budget_, rest - initial_);
    host_buffer fresh(std::max(initial_, rest) + json_padding);
    std::memcpy(fresh.data(), out.memory->as<char>() + begin_, rest);
    end_ = rest;
    begin_ = 0;
    memory_ = std::move(fresh);
    return out;
}

}  // namespace fflight::server
