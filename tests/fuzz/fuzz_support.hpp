// What the fuzz targets share: the server's decoding paths replayed on bytes
// in memory (a JSON line as session.cpp and stdio_session.cpp hand it to the
// request handler; a binary frame as session.cpp's read_binary_frame reads
// it, size limits included), the invariants checked on every outcome, and an
// assertion that aborts, so libFuzzer records the input as a crash.
//
// The same sources build two ways: as libFuzzer targets (FFLIGHT_FUZZ, clang)
// and as Catch2 tests that replay the checked-in corpus and crash inputs
// (tests/fuzz/replay.cpp), so every input that once crashed stays a test.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "fflight/job_codec.hpp"
#include "fflight/protocol.hpp"

namespace fflight::fuzz {

[[noreturn]] void assertion_failed(const char* condition, const std::string& detail, const char* file, int line);

// Checks an invariant; on failure prints `detail` and aborts.
#define FUZZ_ASSERT(condition, detail)                                                                 \
    do {                                                                                               \
        if (!(condition)) ::fflight::fuzz::assertion_failed(#condition, (detail), __FILE__, __LINE__); \
    } while (0)

// Limits small enough for a fuzzer to cross: the decoder's (--max-vertices,
// --max-lights) and the session's --max-message-bytes.
inline constexpr std::size_t max_vertices = 100;
inline constexpr std::size_t max_lights = 8;
inline constexpr std::size_t max_message_bytes = 8192;
// session.cpp reads a refused frame's envelope for its id up to this size.
inline constexpr std::size_t max_id_envelope = std::size_t{1} << 20;
// The token of a server started with --token-file (the dictionary has it).
inline constexpr std::string_view token = "fuzz-token-0123456789";

// The decoder's limits without a token, and with `token` required.
const decode_limits& open_limits();
const decode_limits& token_limits();

// What the request handler would have: the request, or the error it answers
// with (and the id that error echoes).
struct outcome {
    std::optional<request> accepted;
    std::optional<error> refused;
    std::string id = "null";
};

// request_handler::handle_json's decoding on one line (no '\n'): with
// `padded`, the text sits in a buffer with json_padding readable bytes after
// it, as the TCP session passes it; without, as --stdio does.
outcome decode_json_line(std::string_view line, bool padded, const decode_limits& limits = open_limits());

// The next binary frame of `stream`, read as session.cpp reads one: header,
// section table, the frame's size against max_message_bytes, the table
// against the limits, the envelope (or, refused, only its id), the token, the
// sections into the mesh's buffers, then request_handler::handle_binary's
// decoding.
// `consumed` is set to the frame's size. nullopt when the stream ends first
// (the server would wait for more bytes, then time out). `fatal` is set when
// the header cannot be read: the server answers and closes the connection.
std::optional<outcome> read_binary_frame(std::span<const unsigned char> stream, std::size_t& consumed, bool& fatal,
                                         const decode_limits& limits = open_limits(),
                                         std::size_t max_bytes = max_message_bytes);

// The invariants of every outcome of decoding under `limits`:
//  - a refusal is parse_error, invalid_argument, too_large or (a token
//    required) unauthorized, with a message, and its id is "null" or JSON a
//    response can echo;
//  - the error response encodes to JSON and to a binary frame that decode
//    back to the same id, code, field and message;
//  - an accepted light request has a valid job within the limits, and
//    re-encoding it (with the token, if required) as JSON and as a binary
//    frame decodes to the same request, bit for bit.
void check(const outcome& o, const decode_limits& limits = open_limits());

// The same message decoded without a token and with one required: either
// alike, or refused `unauthorized` (field "token") where a token is missing
// or wrong. Something accepted with the token is accepted without it too.
void check_token_agreement(const outcome& open, const outcome& with_token);

// Whether two requests are the same (id text, op, and the job bit for bit,
// padding of the vertex arrays included); "" if so, else what differs.
std::string difference(const request& a, const request& b);
// The same, with `a`'s job given apart (a request owns its job).
std::string difference(const request& a, const request& b, const job* a_job);
// The same for two outcomes (both accepted alike, or both refused alike).
std::string difference(const outcome& a, const outcome& b);

// An encoded binary message as one contiguous frame.
std::string frame_bytes(const binary_message& m);

}  // namespace fflight::fuzz
