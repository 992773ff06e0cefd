// Message framing with no socket (Asio's request_parser is the model): a
// value shown the bytes a connection has buffered, which says what they hold:
// "buffer N bytes and show me again", "a JSON line", "a binary request: read
// its sections into these buffers", or "refuse this message: answer it, then
// skip K bytes". JSON lines and binary frames mix freely. The message limit,
// the section table against the decoder's limits, the token (checked before
// any section is received) and a refused frame's id are decided here, so the
// TCP session, --stdio, the fuzzers and the tests all run this one code.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fflight/binary_frame.hpp"
#include "fflight/error.hpp"
#include "fflight/job_codec.hpp"
#include "fflight/protocol.hpp"
#include "fflight/scene.hpp"

namespace fflight {

struct frame_limits {
    std::size_t max_message_bytes = 0;  // --max-message-bytes
    std::size_t max_id_envelope = 0;    // a refused frame's envelope is read for its id up to this size
    decode_limits decode;               // the section table's limits, and the token
};

// A binary request with its envelope read and its mesh allocated; its
// sections follow in the stream, in the order of `sections`.
struct binary_request_frame {
    std::string envelope;
    fflight::mesh mesh;
    std::vector<binary::section> sections;
    std::uint64_t payload_bytes = 0;  // the sections' bytes, all together

    // Where each section's bytes go (into the mesh's buffers), in stream order.
    std::vector<std::span<std::byte>> targets();
};

class frame_reader {
  public:
    enum class action {
        need,     // buffer at least `need` bytes (after the `consumed` ones), then call next() again
        line,     // a JSON request: `line`
        reserve,  // the frame's sections will take `reserve` bytes: hold them, then call next() again
        frame,    // a binary request: `frame` (read its sections into frame->targets())
        refuse,   // answer `refusal` (echoing `id`, in `encoding`), then skip `skip` bytes of the stream
        end,      // the stream ended between messages
        fail,     // the stream ended inside a message: nothing can be answered
    };

    struct step {
        action what = action::need;
        std::size_t consumed = 0;  // leading bytes of the buffered view this step has used up
        std::size_t need = 0;
        std::uint64_t reserve = 0;
        std::uint64_t skip = 0;
        std::string_view line;  // without its '\n' (and a '\r' before it); points into the view
        wire_encoding encoding = wire_encoding::json;
        std::string id = "null";
        std::optional<error> refusal;
        bool last = false;  // refuse: the stream cannot be resynchronized; read nothing after the answer
        std::optional<binary_request_frame> frame;
    };

    explicit frame_reader(frame_limits limits) : limits_(std::move(limits)) {}

    // `buffered`: the unread bytes, starting where the last step's `consumed`
    // ended; `at_end`: the stream has ended after them.
    step next(std::string_view buffered, bool at_end);
    // The caller cannot buffer what the last `need` asked for, or hold what
    // `reserve` asked for (the server's receive budget): the message is
    // answered with `busy` and skipped, where it can be.
    step cannot_buffer(std::string_view buffered, const error& busy);

    // Inside a message (not between two, nor after the end).
    bool in_message() const { return state_ != state::idle && state_ != state::done; }
    // Inside a binary frame whose header and table are read: it will be answered.
    bool in_frame() const {
        return state_ == state::frame_refused || state_ == state::frame_envelope || state_ == state::frame_reserved;
    }
    const frame_limits& limits() const { return limits_; }

  private:
    // first: a message has begun, its first bytes do not say yet whether it is a frame.
    enum class state { idle, first, json, dropping, frame_head, frame_refused, frame_envelope, frame_reserved, done };

    step start(std::string_view b, bool at_end);
    step classify(std::string_view b, bool at_end);
    step json_line(std::string_view b, bool at_end);
    step drop(std::string_view b, bool at_end);
    step frame_head(std::string_view b, bool at_end);
    step frame_refused(std::string_view b, bool at_end);
    step frame_envelope(std::string_view b, bool at_end);
    step frame_accept(std::string_view b);
    step ended();  // the stream ended inside a message
    step refuse(wire_encoding encoding, std::string id, const error& e, std::size_t consumed, std::uint64_t skip);

    frame_limits limits_;
    state state_ = state::idle;
    std::size_t scanned_ = 0;  // json: leading bytes known to hold no '\n'
    // dropping: the line's bytes so far, its id, and the error when not too_large
    std::uint64_t dropped_ = 0;
    std::string drop_id_;
    std::optional<error> drop_error_;
    // frame_*: the frame's header and table, and what they say
    binary::header header_;
    std::vector<binary::section> sections_;
    std::uint64_t payload_ = 0;
    binary_layout layout_;
    std::optional<error> refusal_;
};

}  // namespace fflight
