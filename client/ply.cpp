// PLY output in the one layout every viewer reads, and a small general PLY reader (ascii and
// binary little-endian, any property types) for reading such files back.
#include "ply.hpp"

#include "file_io.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace fflight::client {

namespace {

// --- writing ---

template <class T>
void put(std::vector<char>& out, T value) {
    char bytes[sizeof(T)];
    std::memcpy(bytes, &value, sizeof(T));
    if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
    out.insert(out.end(), bytes, bytes + sizeof(T));
}

// Clamped to [0,1] and rounded to nearest; NaN gives 0.
std::uint8_t to_unorm8(float c) {
    if (!(c > 0.0f)) return 0;
    if (c >= 1.0f) return 255;
    return static_cast<std::uint8_t>(std::lround(c * 255.0f));
}

std::string header_text(const triangle_mesh& mesh, bool colors) {
    std::ostringstream h;
    h << "ply\nformat binary_little_endian 1.0\ncomment written by fflight\n"
      << "element vertex " << mesh.vertex_count() << "\n"
      << "property float x\nproperty float y\nproperty float z\n"
      << "property float nx\nproperty float ny\nproperty float nz\n";
    if (colors)
        h << "property uchar red\nproperty uchar green\nproperty uchar blue\n"
          << "property uchar alpha\n";
    h << "element face " << mesh.triangle_count() << "\n"
      << "property list uchar int vertex_indices\nend_header\n";
    return h.str();
}

std::vector<char> ply_bytes(const triangle_mesh& mesh, const float* rgba) {
    const bool colors = rgba != nullptr || !mesh.colors.empty();
    const std::string header = header_text(mesh, colors);
    std::vector<char> out(header.begin(), header.end());
    out.reserve(out.size() + mesh.vertex_count() * 28 + mesh.triangle_count() * 13);
    for (std::size_t v = 0; v < mesh.vertex_count(); ++v) {
        for (int k = 0; k < 3; ++k) put(out, mesh.positions[v][k]);
        for (int k = 0; k < 3; ++k) put(out, mesh.normals[v][k]);
        if (!colors) continue;
        for (int k = 0; k < 4; ++k) put(out, to_unorm8(rgba ? rgba[4 * v + k] : mesh.colors[v][k]));
    }
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
        put(out, std::uint8_t{3});
        for (int k = 0; k < 3; ++k) put(out, static_cast<std::int32_t>(mesh.indices[3 * t + k]));
    }
    return out;
}

// --- reading ---

enum class ply_type { int8, uint8, int16, uint16, int32, uint32, float32, float64 };

struct ply_property {
    std::string name;
    ply_type type = ply_type::float32;   // of the value, or of a list's items
    std::optional<ply_type> list_count;  // set for a list property
};

struct ply_element {
    std::string name;
    std::size_t count = 0;
    std::vector<ply_property> properties;
};

struct ply_header {
    bool ascii = false;
    std::vector<ply_element> elements;
};

ply_type parse_type(const std::string& name) {
    static const std::pair<const char*, ply_type> names[] = {
        {"char", ply_type::int8},      {"int8", ply_type::int8},       {"uchar", ply_type::uint8},
        {"uint8", ply_type::uint8},    {"short", ply_type::int16},     {"int16", ply_type::int16},
        {"ushort", ply_type::uint16},  {"uint16", ply_type::uint16},   {"int", ply_type::int32},
        {"int32", ply_type::int32},    {"uint", ply_type::uint32},     {"uint32", ply_type::uint32},
        {"float", ply_type::float32},  {"float32", ply_type::float32}, {"double", ply_type::float64},
        {"float64", ply_type::float64}};
    for (const auto& [n, t] : names)
        if (name == n) return t;
    throw std::runtime_error("unknown property type '" + name + "'");
}

ply_property parse_property(std::istringstream& words) {
    ply_property p;
    std::string type;
    words >> type;
    if (type == "list") {
        std::string count_type, item_type;
        words >> count_type >> item_type;
        p.list_count = parse_type(count_type);
        type = item_type;
    }
    p.type = parse_type(type);
    if (!(words >> p.name)) throw std::runtime_error("property without a name");
    return p;
}

ply_header read_header(std::istream& in) {
    std::string line;
    if (!std::getline(in, line) || line.rfind("ply", 0) != 0) throw std::runtime_error("not a PLY file");
    ply_header h;
    while (std::getline(in, line)) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        std::istringstream words(line);
        std::string keyword;
        words >> keyword;
        if (keyword == "end_header") return h;
        if (keyword == "format") {
            std::string format;
            words >> format;
            if (format != "ascii" && format != "binary_little_endian")
                throw std::runtime_error("unsupported format '" + format + "'");
            h.ascii = format == "ascii";
        } else if (keyword == "element") {
            ply_element e;
            if (!(words >> e.name >> e.count)) throw std::runtime_error("bad line '" + line + "'");
            h.elements.push_back(e);
        } else if (keyword == "property") {
            if (h.elements.empty()) throw std::runtime_error("property before any element");
            h.elements.back().properties.push_back(parse_property(words));
        }
        // comment, obj_info and blank lines carry nothing we need.
    }
    throw std::runtime_error("no end_header");
}

template <class T>
double read_binary(std::istream& in) {
    char bytes[sizeof(T)];
    if (!in.read(bytes, sizeof(T))) throw std::runtime_error("unexpected end of data");
    if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
    T value;
    std::memcpy(&value, bytes, sizeof(T));
    return static_cast<double>(value);
}

double read_value(std::istream& in, bool ascii, ply_type t) {
    if (ascii) {
        double value;
        if (!(in >> value)) throw std::runtime_error("unexpected end of data");
        return value;
    }
    switch (t) {
        case ply_type::int8:
            return read_binary<std::int8_t>(in);
        case ply_type::uint8:
            return read_binary<std::uint8_t>(in);
        case ply_type::int16:
            return read_binary<std::int16_t>(in);
        case ply_type::uint16:
            return read_binary<std::uint16_t>(in);
        case ply_type::int32:
            return read_binary<std::int32_t>(in);
        case ply_type::uint32:
            return read_binary<std::uint32_t>(in);
        case ply_type::float32:
            return read_binary<float>(in);
        case ply_type::float64:
            return read_binary<double>(in);
    }
    return 0.0;
}

// One element's item: the value of each scalar property, the items of each list property.
struct ply_item {
    std::vector<double> values;
    std::vector<std::vector<double>> lists;
};

void read_item(std::istream& in, bool ascii, const ply_element& e, ply_item& item) {
    item.values.assign(e.properties.size(), 0.0);
    item.lists.resize(e.properties.size());
    for (std::size_t p = 0; p < e.properties.size(); ++p) {
        const ply_property& prop = e.properties[p];
        if (!prop.list_count) {
            item.values[p] = read_value(in, ascii, prop.type);
            continue;
        }
        const double n = read_value(in, ascii, *prop.list_count);
        if (n < 0 || n > 1e6) throw std::runtime_error("bad list length in " + e.name);
        item.lists[p].clear();
        for (int i = 0; i < static_cast<int>(n); ++i) item.lists[p].push_back(read_value(in, ascii, prop.type));
    }
}

std::optional<std::size_t> find_property(const ply_element& e, const std::string& name) {
    for (std::size_t p = 0; p < e.properties.size(); ++p)
        if (e.properties[p].name == name) return p;
    return std::nullopt;
}

// The positions of the named scalar properties; throws if a required one is missing.
std::vector<std::size_t> scalar_properties(const ply_element& e, std::initializer_list<const char*> names) {
    std::vector<std::size_t> out;
    for (const char* name : names) {
        const auto p = find_property(e, name);
        if (!p || e.properties[*p].list_count)
            throw std::runtime_error("vertices have no scalar property '" + std::string(name) + "'");
        out.push_back(*p);
    }
    return out;
}

void read_vertices(std::istream& in, bool ascii, const ply_element& e, triangle_mesh& mesh) {
    const auto pos = scalar_properties(e, {"x", "y", "z", "nx", "ny", "nz"});
    const auto red = find_property(e, "red"), alpha = find_property(e, "alpha");
    const bool colors = red.has_value();
    const auto rgb = colors ? scalar_properties(e, {"red", "green", "blue"}) : pos;
    // 8-bit colors are stored as 0..255, float colors as 0..1.
    const auto scale = [&](std::size_t p) {
        const ply_type t = e.properties[p].type;
        return t == ply_type::float32 || t == ply_type::float64 ? 1.0 : 1.0 / 255.0;
    };
    ply_item item;
    for (std::size_t v = 0; v < e.count; ++v) {
        read_item(in, ascii, e, item);
        const auto f = [&](std::size_t p) { return static_cast<float>(item.values[p]); };
        mesh.positions.emplace_back(f(pos[0]), f(pos[1]), f(pos[2]));
        mesh.normals.emplace_back(f(pos[3]), f(pos[4]), f(pos[5]));
        if (!colors) continue;
        glm::vec4 c(1.0f);
        for (int k = 0; k < 3; ++k) c[k] = static_cast<float>(item.values[rgb[k]] * scale(rgb[k]));
        if (alpha) c.a = static_cast<float>(item.values[*alpha] * scale(*alpha));
        mesh.colors.push_back(c);
    }
}

void read_faces(std::istream& in, bool ascii, const ply_element& e, triangle_mesh& mesh) {
    auto list = find_property(e, "vertex_indices");
    if (!list) list = find_property(e, "vertex_index");
    if (!list || !e.properties[*list].list_count) throw std::runtime_error("faces have no vertex_indices list");
    ply_item item;
    for (std::size_t f = 0; f < e.count; ++f) {
        read_item(in, ascii, e, item);
        const std::vector<double>& corners = item.lists[*list];
        for (const double c : corners)
            if (c < 0 || c > std::numeric_limits<std::uint32_t>::max() || c != std::floor(c))
                throw std::runtime_error("bad vertex index " + std::to_string(c));
        // A polygon becomes a fan of triangles around its first corner.
        for (std::size_t k = 2; k < corners.size(); ++k)
            for (const double c : {corners[0], corners[k - 1], corners[k]})
                mesh.indices.push_back(static_cast<std::uint32_t>(c));
    }
}

triangle_mesh read_ply_stream(std::istream& in) {
    const ply_header header = read_header(in);
    triangle_mesh mesh;
    bool have_vertices = false;
    for (const ply_element& e : header.elements) {
        if (e.name == "vertex") {
            read_vertices(in, header.ascii, e, mesh);
            have_vertices = true;
        } else if (e.name == "face") {
            read_faces(in, header.ascii, e, mesh);
        } else {
            ply_item skipped;
            for (std::size_t i = 0; i < e.count; ++i) read_item(in, header.ascii, e, skipped);
        }
    }
    if (!have_vertices) throw std::runtime_error("no vertex element");
    return mesh;
}

}  // namespace

void write_ply(const std::string& path, const triangle_mesh& mesh, const float* rgba) {
    const std::string context = "cannot write " + path;
    check_mesh(mesh, context);
    // The format's indices are signed 32-bit.
    if (mesh.vertex_count() > std::size_t{std::numeric_limits<std::int32_t>::max()})
        throw std::runtime_error(context + ": too many vertices for PLY");
    const std::vector<char> bytes = ply_bytes(mesh, rgba);
    write_whole_file(path, std::string_view(bytes.data(), bytes.size()));
}

triangle_mesh read_ply(const std::string& path) {
    const std::string context = "cannot read " + path;
    check_readable(path);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error(context + ": cannot open");
    triangle_mesh mesh;
    try {
        mesh = read_ply_stream(in);
    } catch (const std::runtime_error& e) {
        throw std::runtime_error(context + ": " + e.what());
    }
    check_mesh(mesh, context);
    return mesh;
}

}  // namespace fflight::client
