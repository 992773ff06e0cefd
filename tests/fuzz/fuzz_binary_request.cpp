// libFuzzer target: the bytes of a whole connection, read as session.cpp's
// read loop reads them: whitespace between messages skipped, a message
// starting with the magic "FFLB" read as a binary frame (header, section
// table, the frame's declared size against --max-message-bytes, the table
// against the limits, envelope, sections into the mesh's buffers, then the
// envelope's decoding), anything else as a JSON line. A header that cannot be
// read ends the connection, as in the server. Every message is read both as
// a server without a token and as one that requires one would read it, and
// every answer is held to fuzz::check's invariants.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>

#include "fflight/binary_frame.hpp"
#include "fuzz_support.hpp"

namespace {
bool is_space(unsigned char c) { return c == ' ' || c == '\n' || c == '\r' || c == '\t'; }
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace fflight;
    using namespace fflight::fuzz;
    const std::span<const unsigned char> input(data, size);
    std::size_t at = 0;
    while (at < input.size()) {
        if (is_space(input[at])) {
            ++at;
            continue;
        }
        const std::span<const unsigned char> rest = input.subspan(at);
        if (rest.size() >= binary::magic.size() &&
            std::memcmp(rest.data(), binary::magic.data(), binary::magic.size()) == 0) {
            std::size_t consumed = 0, consumed_with_token = 0;
            bool fatal = false, fatal_with_token = false;
            const auto o = read_binary_frame(rest, consumed, fatal);
            // The same frame at a server that requires a token (--token-file).
            const auto t = read_binary_frame(rest, consumed_with_token, fatal_with_token, token_limits());
            FUZZ_ASSERT(o.has_value() == t.has_value() && consumed == consumed_with_token && fatal == fatal_with_token,
                        "a required token changes how much of the stream a frame takes");
            if (!o) break;  // the stream ends inside the frame: the server times the connection out
            FUZZ_ASSERT(consumed > 0 && consumed <= rest.size(), "a frame's size is not within the stream");
            check(*o);
            check(*t, token_limits());
            check_token_agreement(*o, *t);
            if (fatal) {
                FUZZ_ASSERT(o->refused && o->refused->code() == error_code::parse_error && o->id == "null",
                            "an unreadable header is answered with parse_error and id null");
                break;  // the server closes the connection after that answer
            }
            at += consumed;
            continue;
        }
        // A JSON line, as read_json_line reads it.
        const std::string_view text(reinterpret_cast<const char*>(rest.data()), rest.size());
        const std::size_t nl = text.find('\n');
        std::string_view line = text.substr(0, nl);
        at += nl == std::string_view::npos ? rest.size() : nl + 1;
        if (line.size() >= max_message_bytes) continue;  // answered too_large unread
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        const outcome open = decode_json_line(line, true);
        check(open);
        const outcome with_token = decode_json_line(line, true, token_limits());
        check(with_token, token_limits());
        check_token_agreement(open, with_token);
    }
    return 0;
}
