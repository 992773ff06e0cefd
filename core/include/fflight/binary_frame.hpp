// The binary encoding's framing (docs/PROTOCOL.md, "Binary frames"): a fixed
// 16-byte header, a table of sections with their byte lengths, a JSON
// envelope, then the sections' raw bytes. Sizes are all known before any
// payload arrives, so a receiver can refuse or allocate exactly.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace fflight::binary {

inline constexpr std::array<unsigned char, 4> magic = {'F', 'F', 'L', 'B'};
inline constexpr std::uint16_t version = 1;
inline constexpr std::size_t header_bytes = 16;
inline constexpr std::size_t section_entry_bytes = 16;
// A scene's request has 3 sections an object (positions, normals, colors)
// for up to decode_limits::max_objects' default of 8192 objects.
inline constexpr std::size_t max_sections = 3 * 8192;

enum class section_kind : std::uint32_t {
    positions = 1,  // request: float32 xyz per vertex
    normals = 2,    // request: float32 xyz per vertex
    colors = 3,     // request: float32 rgba per vertex
    front = 16,     // response
    back = 17,
    front_secondary = 18,
    back_secondary = 19,
};

enum class section_format : std::uint32_t { float32 = 1, unorm8 = 2 };

struct section {
    section_kind kind;
    section_format format;
    std::uint64_t bytes;
};

struct header {
    std::uint16_t section_count = 0;
    std::uint32_t envelope_bytes = 0;
};

// Whether `first` (at least one byte) starts a binary frame rather than JSON.
inline bool starts_frame(unsigned char first) { return first == magic[0]; }

// Parses the fixed header; throws fflight::error (parse_error) when it is not
// one of ours.
header parse_header(std::span<const unsigned char, header_bytes> bytes);
// Parses the section table (section_count entries).
std::vector<section> parse_sections(std::span<const unsigned char> bytes, std::size_t count);

// Header + section table + envelope, ready to be followed by the sections.
std::string encode_head(const std::vector<section>& sections, std::string_view envelope);

std::string_view to_string(section_kind k);

}  // namespace fflight::binary
