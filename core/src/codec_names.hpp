// The JSON names of the job's and the protocol's enumerations, for the
// decoders (read_enum) and the encoders (name_of) alike. Private to the
// codec (core/src).
#pragma once

#include <cstddef>
#include <string_view>
#include <utility>

#include "fflight/protocol.hpp"
#include "fflight/scene.hpp"

namespace fflight::codec {

inline constexpr std::pair<std::string_view, color_control> color_control_names[] = {
    {"single_color", color_control::single_color}, {"separate_specular_color", color_control::separate_specular_color}};
inline constexpr std::pair<std::string_view, face> face_names[] = {
    {"front", face::front}, {"back", face::back}, {"front_and_back", face::front_and_back}};
inline constexpr std::pair<std::string_view, color_material_mode> mode_names[] = {
    {"emission", color_material_mode::emission},
    {"ambient", color_material_mode::ambient},
    {"diffuse", color_material_mode::diffuse},
    {"specular", color_material_mode::specular},
    {"ambient_and_diffuse", color_material_mode::ambient_and_diffuse}};
inline constexpr std::pair<std::string_view, color_format> format_names[] = {{"float32", color_format::float32},
                                                                             {"unorm8", color_format::unorm8}};
inline constexpr std::pair<std::string_view, job_priority> priority_names[] = {
    {"high", job_priority::high}, {"normal", job_priority::normal}, {"low", job_priority::low}};
inline constexpr std::pair<std::string_view, op_kind> op_names[] = {
    {"light", op_kind::light}, {"health", op_kind::health}, {"info", op_kind::info}, {"stats", op_kind::stats}};

template <class Enum, std::size_t N>
std::string_view name_of(Enum value, const std::pair<std::string_view, Enum> (&names)[N]) {
    for (const auto& [name, v] : names) {
        if (v == value) return name;
    }
    return names[0].first;
}

}  // namespace fflight::codec
