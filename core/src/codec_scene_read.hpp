// Reading a job's scene fields (material, lights, light model, ...) from
// JSON: shared by requests (server side) and scene files (client side).
// Private to the codec (core/src).
#pragma once

#include <string_view>

#include "codec_json_read.hpp"
#include "fflight/job_codec.hpp"

namespace fflight::codec {

// Reads one top-level job field into `s`; false when `key` is not one.
bool read_scene_field(std::string_view key, element v, scene& s, const decode_limits& limits);

}  // namespace fflight::codec
