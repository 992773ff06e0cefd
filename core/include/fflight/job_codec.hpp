// The protocol codec: JSON text and binary frames to and from the typed
// messages of protocol.hpp. The only place that knows JSON; simdjson parses
// (fast on big vertex arrays), std::to_chars writes the bulk numbers, and
// nlohmann-json builds the small objects. One file a direction and side:
// core/src/codec_request_decode.cpp and codec_response_encode.cpp (server),
// codec_request_encode.cpp and codec_response_decode.cpp (client); what they
// share in codec_json_read, codec_json_write, codec_names, codec_scene_read;
// a refused request's id in codec_peek.cpp. The client's other JSON: the
// bench report (report_codec.hpp) and the reply skimmer (response_skimmer.hpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fflight/access_token.hpp"
#include "fflight/binary_frame.hpp"
#include "fflight/protocol.hpp"

namespace fflight {

// What the decoder enforces, named by the server's config: size limits
// (too_large) and the token a server may require (unauthorized).
struct decode_limits {
    std::size_t max_vertices = 1u << 24;
    std::size_t max_lights = 4096;
    std::shared_ptr<const access_token> token;  // none: no token required
    std::size_t max_objects = 8192;             // objects of a scene job (max_vertices counts them all together)
};

// The largest deadline_ms a job may ask for (an hour): beyond, invalid_argument.
inline constexpr std::int64_t max_deadline_ms = 3'600'000;

// Bytes simdjson may read past the end of a text given as `padded`.
inline constexpr std::size_t json_padding = 64;

// ---- requests (server side) --------------------------------------------

// One JSON request (without its '\n'). `padded`: json_padding readable bytes
// follow the text. Throws fflight::error; `id` is set as soon as the id is
// known, so an error response can echo it, and `*op` (when given) as soon as
// the op is (unknown until then, or when "op" names none).
request decode_json_request(std::string_view text, bool padded, const decode_limits& limits, std::string& id,
                            op_kind* op = nullptr);

// A binary request's section table: checks kinds, formats and sizes against
// the limits and returns the vertex count and whether colors come along.
struct binary_layout {
    std::size_t vertices = 0;  // all objects' together
    bool colors = false;
    // A scene's sections (positions, normals[, colors] an object): its objects'.
    std::vector<mesh::part> parts;
};
binary_layout check_binary_request(const std::vector<binary::section>& sections, const decode_limits& limits);

// A binary request's envelope (the job's non-bulk fields as JSON), with its
// vertex arrays already received into `m` (a scene's objects placed as
// mesh::allocate_parts places them, `m.parts` saying how many vertices each).
request decode_binary_request(std::string_view envelope, mesh m, const decode_limits& limits, std::string& id,
                              op_kind* op = nullptr);

// The id of a request that is refused unread ("null" when there is none).
std::string peek_id(std::string_view envelope);
// The id of a request whose text starts `{"id":…` (what fflight and most
// clients write), from a prefix too long or too partial to parse whole;
// "null" otherwise. So a refused line's answer still names its request.
std::string leading_id(std::string_view text);

// When the server requires a token: throws `unauthorized` unless the
// envelope (a binary frame's JSON part) carries it, so a frame can be
// refused before its sections are received. Throws what the decoder would
// for an envelope it cannot read that far.
void check_token(std::string_view envelope, const decode_limits& limits);

// ---- responses (server side) --------------------------------------------

// One JSON line, '\n' included.
std::string encode_json_response(const response& r);

// The same line in pooled, page-aligned memory, never zero-filled first:
// for big responses (tens of megabytes of numbers), where a std::string's
// growth would clear and fault in fresh pages each time.
struct json_text {
    host_buffer buffer;
    std::size_t length = 0;
    std::span<const std::byte> bytes() const { return {buffer.data(), length}; }
};
json_text encode_json_response_pooled(const response& r);

// A binary frame: `head` (header, table, envelope), then `sections` in order.
// The sections point into r.colors, which must outlive the write.
struct binary_message {
    std::string head;
    std::vector<std::span<const std::byte>> sections;
    std::size_t size() const;
};
binary_message encode_binary_response(const response& r);

// ---- the client side ------------------------------------------------------

// A scene file: a job of JOB-FORMAT.md without the mesh (id and op allowed).
scene decode_scene(std::string_view json);

// Requests. `id` is JSON text (a number or a quoted string); `token` the
// server's shared secret, when it requires one (sent as "token").
std::string encode_json_request(std::string_view id, const job& j, std::string_view token = {});
binary_message encode_binary_request(std::string_view id, const job& j, std::string_view token = {});
std::string encode_simple_request(std::string_view id, op_kind op, std::string_view token = {});  // health, info, stats

// Responses as a client reads them. `colors` holds the sections of a binary
// response, already received.
response decode_json_response(std::string_view text);
response decode_binary_response(std::string_view envelope, lit_colors colors);

// Appends `count` floats as a JSON array ("[1,0.5]"): shortest round-trip
// text, and ±FLT_MAX for infinities (JSON has no infinity).
void append_json_floats(std::string& out, const float* values, std::size_t count);

}  // namespace fflight
