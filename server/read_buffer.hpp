// A connection's read buffer and its share of the receive budget: unread
// bytes at the front of pooled memory (not zeroed), with json_padding
// readable bytes after its capacity so simdjson reads a line in place. It
// grows while one message is read, up to --max-message-bytes and within the
// budget (--max-receive-bytes), and goes back to its initial size after.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string_view>

#include "fflight/host_buffer.hpp"
#include "server_context.hpp"

namespace fflight::server {

class read_buffer {
  public:
    read_buffer(std::size_t initial, receive_budget& budget);

    std::string_view unread() const { return {data() + begin_, end_ - begin_}; }
    std::size_t size() const { return end_ - begin_; }
    std::size_t capacity() const { return memory_.size() - json_padding; }
    void consume(std::size_t n);

    // Makes room to read into until `bytes` are unread: grows (false: the
    // budget has no room) or moves the unread bytes to the front.
    bool make_room(std::size_t bytes, std::size_t max_message_bytes);
    // Where the next read goes, after the unread bytes.
    std::span<char> space() { return {data() + end_, capacity() - end_}; }
    void commit(std::size_t n) { end_ += n; }

    // Moves up to `dst.size()` unread bytes into `dst`; how many.
    std::size_t take(std::span<std::byte> dst);
    // Drops up to `bytes` unread bytes, and the buffer's contents with them
    // when that empties it (room to skip more); how many.
    std::size_t drop(std::uint64_t bytes);
    // Back to the initial size, with the budget's share, when what is unread fits.
    void shrink();
    // Gives the memory (and its budget share) holding a line being decoded
    // to whoever decodes it; what follows the line is kept in a fresh buffer.
    struct handed_off {
        std::shared_ptr<host_buffer> memory;
        std::shared_ptr<budget_lease> lease;
    };
    handed_off hand_off();

  private:
    const char* data() const { return memory_.as<char>(); }
    char* data() { return memory_.as<char>(); }

    const std::size_t initial_;
    receive_budget& budget_;
    host_buffer memory_;
    budget_lease lease_;  // what memory_ holds beyond the initial size
    std::size_t begin_ = 0, end_ = 0;
};

}  // namespace fflight::server
