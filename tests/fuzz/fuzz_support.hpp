// What the fuzz targets share: the server's decoding paths replayed on bytes
// in memory (a JSON line as the sessions hand it to the request handler; a
// connection's bytes as the TCP session reads them, through the same
// frame_reader, size limits included), the invariants checked on every
// outcome, and an assertion that aborts, so libFuzzer records the input as a
// crash.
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
#include <vector>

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
// A refused frame's envelope is read for its id up to this size: an accepted
// job's envelope always fits, and inputs can declare more.
inline constexpr std::size_t id_envelope_limit = max_message_bytes;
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

// One message of a connection's bytes, and where in the stream it ended.
// `last`: a header the server cannot read (it answers, then closes).
struct message {
    outcome result;
    std::size_t end = 0;
    bool last = false;
};

// A connection's bytes read by frame_reader as the TCP session reads them
// (each frame's sections copied from the stream into its mesh's buffers),
// every message with what the request handler answers. Stops where the
// reader stops, and where the stream ends inside a message (the server waits
// for the rest, then times the connection out). `trickle`: the bytes are shown
// to the reader as a client sending one at a time would deliver them (never
// more than a step needs), instead of all at once.
std::vector<message> read_stream(std::span<const unsigned char> stream, const decode_limits& limits = open_limits(),
                                 bool trickle = false, std::size_t max_bytes = max_message_bytes);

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

// Whether two requests are the same: every field compared whole by
// record_compare (id text, op, the job bit for bit, padding of the vertex
// arrays included, and zero); "" if so, else where they first differ.
std::string difference(const request& a, const request& b);
// The same, with `a`'s job given apart (a request owns its job).
std::string difference(const request& a, const request& b, const job* a_job);
// The same for two outcomes (both accepted alike, or both refused alike).
std::string difference(const outcome& a, const outcome& b);

// An encoded binary message as one contiguous frame.
std::string frame_bytes(const binary_message& m);

}  // namespace fflight::fuzz
