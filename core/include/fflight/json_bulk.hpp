// The fast path for a big JSON request's vertex arrays (the codec's
// decode_json_request), and a big response's colors: its mesh is read here, straight into the mesh's
// buffers, and the rest of the request (the small members) is left to
// simdjson's DOM as a text of its own. simdjson spends most of a big job's
// parse on the tape of its millions of numbers; the arrays here are read in
// one pass, each number by the JSON grammar, to the same double simdjson
// makes of it (correctly rounded) and then to float, as job_codec does.
//
// Only the plain case is taken: a top-level object whose keys have no escape,
// one "mesh" object holding "positions", "normals" and maybe "colors", each
// an array of numbers whose counts agree, within the vertex limit. Anything
// else (an error of any kind included) returns nothing, and the caller reads
// the whole text with simdjson as for any request, so every error message is
// the one the DOM path gives.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include "fflight/scene.hpp"

namespace fflight::json_bulk {

struct split_request {
    std::string envelope;  // the request's members but "mesh", as a JSON object, in their order
    mesh vertices;
};

std::optional<split_request> split_mesh(std::string_view text, std::size_t max_vertices);

// The same for a big response (client side): its float32 color arrays
// ("front", "back", "front_secondary", "back_secondary", at the top level)
// read here, the rest left as the envelope; vertex_count as the DOM path
// sets it. Nothing for anything but the plain case (8-bit colors included).
struct split_response {
    std::string envelope;
    lit_colors colors;
};

std::optional<split_response> split_colors(std::string_view text);

// One JSON number at [p, end) by the JSON grammar, as simdjson's DOM reads
// it: to the correctly rounded double; an integer literal as an integer ("-0"
// is 0). Advances p past it. False for what is not a number, and for what
// the fast path leaves to simdjson (integers beyond 2^53, values out of
// double's range). `end` must not be a digit, '.', 'e', 'E', '+' or '-'.
bool parse_number(const char*& p, const char* end, double& value);

}  // namespace fflight::json_bulk
