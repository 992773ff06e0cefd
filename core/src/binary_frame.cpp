#include "fflight/binary_frame.hpp"

#include <cstring>

#include "fflight/error.hpp"

namespace fflight::binary {
namespace {

std::uint16_t get16(const unsigned char* p) { return static_cast<std::uint16_t>(p[0] | p[1] << 8); }
std::uint32_t get32(const unsigned char* p) {
    return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
           static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}
std::uint64_t get64(const unsigned char* p) {
    return static_cast<std::uint64_t>(get32(p)) | static_cast<std::uint64_t>(get32(p + 4)) << 32;
}
void put16(std::string& s, std::uint16_t v) {
    s.push_back(static_cast<char>(v & 0xff));
    s.push_back(static_cast<char>(v >> 8));
}
void put32(std::string& s, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void put64(std::string& s, std::uint64_t v) {
    for (int i = 0; i < 8; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

}  // namespace

header parse_header(std::span<const unsigned char, header_bytes> b) {
    if (std::memcmp(b.data(), magic.data(), magic.size()) != 0) {
        throw error(error_code::parse_error, "", "not a binary frame: the magic bytes are not 'FFLB'");
    }
    const std::uint16_t v = get16(b.data() + 4);
    if (v != version) {
        throw error(error_code::parse_error, "",
                    "binary frame version " + std::to_string(v) + " is not supported (this server speaks version " +
                        std::to_string(version) + ")");
    }
    header h;
    h.section_count = get16(b.data() + 6);
    h.envelope_bytes = get32(b.data() + 8);
    if (h.section_count > max_sections) {
        throw error(error_code::parse_error, "",
                    "a binary frame has at most " + std::to_string(max_sections) + " sections, this one declares " +
                        std::to_string(h.section_count));
    }
    if (get32(b.data() + 12) != 0) throw error(error_code::parse_error, "", "binary frame flags must be 0");
    return h;
}

std::vector<section> parse_sections(std::span<const unsigned char> b, std::size_t count) {
    std::vector<section> out;
    for (std::size_t i = 0; i < count; ++i) {
        const unsigned char* p = b.data() + i * section_entry_bytes;
        out.push_back({static_cast<section_kind>(get32(p)), static_cast<section_format>(get32(p + 4)), get64(p + 8)});
    }
    return out;
}

std::string encode_head(const std::vector<section>& sections, std::string_view envelope) {
    std::string s;
    s.reserve(header_bytes + sections.size() * section_entry_bytes + envelope.size());
    s.append(reinterpret_cast<const char*>(magic.data()), magic.size());
    put16(s, version);
    put16(s, static_cast<std::uint16_t>(sections.size()));
    put32(s, static_cast<std::uint32_t>(envelope.size()));
    put32(s, 0);
    for (const section& sec : sections) {
        put32(s, static_cast<std::uint32_t>(sec.kind));
        put32(s, static_cast<std::uint32_t>(sec.format));
        put64(s, sec.bytes);
    }
    s.append(envelope);
    return s;
}

std::string_view to_string(section_kind k) {
    switch (k) {
        case section_kind::positions:
            return "positions";
        case section_kind::normals:
            return "normals";
        case section_kind::colors:
            return "colors";
        case section_kind::front:
            return "front";
        case section_kind::back:
            return "back";
        case section_kind::front_secondary:
            return "front_secondary";
        case section_kind::back_secondary:
            return "back_secondary";
    }
    return "unknown";
}

}  // namespace fflight::binary
