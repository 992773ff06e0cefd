// libFuzzer target: JSON request lines, through the decoder the server runs
// on each of them (request_handler::handle_json). The input is split into
// lines as the sessions split a connection's bytes; every line is decoded
// twice, padded as the TCP session passes it and unpadded as --stdio does,
// and both must agree. Every outcome is held to fuzz::check's invariants:
// only documented errors, answers that read back, and accepted jobs that are
// valid and round-trip bit-exactly through both encodings. Each line is also
// decoded as a server with a required token would, which must refuse it as
// unauthorized or treat it alike. And each line grown past 16 KiB with
// trailing spaces, so that a big job's fast path for its arrays (json_bulk)
// reads it, must be decoded as the line itself.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace fflight::fuzz;
    const std::string_view input(reinterpret_cast<const char*>(data), size);
    std::size_t at = 0;
    while (at < input.size()) {
        std::size_t end = input.find('\n', at);
        if (end == std::string_view::npos) end = input.size();
        std::string_view line = input.substr(at, end - at);
        at = end + 1;
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        if (line.find_first_not_of(" \t\r") == std::string_view::npos) continue;  // blank: skipped by both
        const outcome padded = decode_json_line(line, true);
        const outcome unpadded = decode_json_line(line, false);
        const std::string d = difference(padded, unpadded);
        FUZZ_ASSERT(d.empty(), "padded and unpadded decoding disagree: " + d);
        check(padded);
        std::string grown(line);
        grown.append(16384, ' ');
        const std::string g = difference(padded, decode_json_line(grown, true));
        FUZZ_ASSERT(g.empty(), "the line grown past json_bulk's threshold decodes otherwise: " + g);
        // The same line at a server that requires a token (--token-file).
        const outcome with_token = decode_json_line(line, true, token_limits());
        check(with_token, token_limits());
        check_token_agreement(padded, with_token);
    }
    return 0;
}
