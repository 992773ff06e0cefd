// libFuzzer target: the bytes of a whole connection, read by the server's own
// frame_reader as the TCP session reads them: whitespace between messages
// skipped, a message starting with the magic "FFLB" read as a binary frame
// (header, section table, the frame's declared size against
// --max-message-bytes, the table against the limits, envelope, token,
// sections into the mesh's buffers, then the envelope's decoding), anything
// else as a JSON line. A header that cannot be read ends the connection, as in
// the server. The stream is read twice, all at once and trickled in a byte at
// a time, which must give the same messages; and as a server without a token
// and one that requires one, which must split it alike. Every answer is held
// to fuzz::check's invariants.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace fflight;
    using namespace fflight::fuzz;
    const std::span<const unsigned char> input(data, size);
    const std::vector<message> open = read_stream(input);
    // The same bytes at a server that requires a token (--token-file).
    const std::vector<message> with_token = read_stream(input, token_limits());
    const std::vector<message> trickled = read_stream(input, open_limits(), true);
    FUZZ_ASSERT(open.size() == with_token.size(), "a required token changes how the stream is split into messages");
    FUZZ_ASSERT(open.size() == trickled.size(), "a trickled stream is split into other messages");
    for (std::size_t i = 0; i < open.size(); ++i) {
        const message& o = open[i];
        const message& t = with_token[i];
        FUZZ_ASSERT(o.end == t.end && o.last == t.last,
                    "a required token changes how much of the stream a message takes");
        FUZZ_ASSERT(o.end == trickled[i].end && o.last == trickled[i].last,
                    "a trickled message takes another part of the stream");
        const std::string d = difference(o.result, trickled[i].result);
        FUZZ_ASSERT(d.empty(), "a trickled message reads otherwise: " + d);
        check(o.result);
        check(t.result, token_limits());
        check_token_agreement(o.result, t.result);
        if (o.last) {
            FUZZ_ASSERT(
                o.result.refused && o.result.refused->code() == error_code::parse_error && o.result.id == "null",
                "an unreadable header is answered with parse_error and id null");
        }
    }
    return 0;
}
