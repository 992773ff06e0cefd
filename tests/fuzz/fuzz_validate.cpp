// libFuzzer target: job validation on typed jobs, built from the input as a
// sequence of edits to a default job (GL's defaults, one light, one vertex),
// so values no JSON text can carry (NaN, infinities, denormals, exact
// boundaries such as 90 and 180) reach validate() directly. Checked:
//  - validate() accepts exactly the jobs LIGHTING.md's rules allow (an
//    independent statement of the rules below), and refuses the others with
//    invalid_argument naming a field;
//  - an accepted job round-trips bit-exactly through the JSON and binary
//    request encodings (and whatever the decoder then makes of it holds to
//    fuzz::check's invariants);
//  - the CPU reference lights it without NaN ("output is never NaN"), within
//    [0,1] when clamped, with secondary alpha 0, and its light response
//    reads back the same through JSON (and the pooled encoder writes the same
//    bytes as the plain one).
//
// Input format: empty is the default job. Then, until the input ends, an
// operation byte (taken modulo the number of operations) and its operands;
// a number is a tag byte and, for tags below 64, four raw little-endian
// bytes of a float32, else a value from `specials`.
#include <array>
#include <bit>
#include <cfloat>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "fflight/geometry.hpp"
#include "fflight/job_codec.hpp"
#include "fflight/reference.hpp"
#include "fflight/validate.hpp"
#include "fuzz_support.hpp"

namespace {

using namespace fflight;
using fflight::fuzz::outcome;

constexpr float inf = std::numeric_limits<float>::infinity();
const float specials[] = {0.0f,
                          -0.0f,
                          1.0f,
                          -1.0f,
                          0.5f,
                          2.0f,
                          90.0f,
                          180.0f,
                          128.0f,
                          std::nextafter(128.0f, inf),
                          std::nextafter(90.0f, inf),
                          std::nextafter(180.0f, 0.0f),
                          std::nextafter(0.0f, -1.0f),
                          std::numeric_limits<float>::denorm_min(),
                          FLT_MIN,
                          FLT_MAX,
                          -FLT_MAX,
                          inf,
                          -inf,
                          std::numeric_limits<float>::quiet_NaN(),
                          1e-20f,
                          1e20f,
                          1e38f,
                          0.70710677f,
                          3.0f,
                          -1e30f,
                          1e-7f};
constexpr std::size_t special_count = sizeof specials / sizeof specials[0];

class reader {
  public:
    reader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
    bool empty() const { return at_ >= size_; }
    std::uint8_t byte() { return at_ < size_ ? data_[at_++] : 0; }
    float number() {
        const std::uint8_t tag = byte();
        if (tag >= 64) return specials[(tag - 64u) % special_count];
        std::uint32_t bits = 0;
        for (int i = 0; i < 4; ++i) bits |= static_cast<std::uint32_t>(byte()) << (8 * i);
        return std::bit_cast<float>(bits);
    }

  private:
    const std::uint8_t* data_;
    std::size_t size_;
    std::size_t at_ = 0;
};

constexpr std::size_t max_vertices = 7;

// The job being edited: the scene, and the mesh as plain arrays.
struct draft {
    scene s;
    std::size_t vertices = 1;
    bool has_colors = false;
    std::vector<float> positions = {0.0f, 0.0f, 0.0f};
    std::vector<float> normals = {0.0f, 0.0f, 1.0f};
    std::vector<float> colors = {1.0f, 1.0f, 1.0f, 1.0f};

    draft() { s.lights = {light::gl_default(0)}; }

    void resize(std::size_t n) {
        for (std::size_t v = vertices; v < n; ++v) {
            positions.insert(positions.end(), {static_cast<float>(v), 0.0f, 0.0f});
            normals.insert(normals.end(), {0.0f, 0.0f, 1.0f});
            colors.insert(colors.end(), {1.0f, 0.5f, 0.25f, 1.0f});
        }
        positions.resize(3 * n);
        normals.resize(3 * n);
        colors.resize(4 * n);
        vertices = n;
    }

    std::unique_ptr<job> build() const {
        auto j = std::make_unique<job>();
        j->scene = s;
        j->mesh = mesh::allocate(vertices, has_colors);
        if (vertices > 0) {
            std::memcpy(j->mesh.position_data(), positions.data(), 12 * vertices);
            std::memcpy(j->mesh.normal_data(), normals.data(), 12 * vertices);
            if (has_colors) std::memcpy(j->mesh.color_data(), colors.data(), 16 * vertices);
        }
        return j;
    }
};

float& material_field(material& m, std::uint8_t b) {
    const int component = (b >> 4) & 3;
    switch (((b >> 1) & 7) % 5) {
        case 0:
            return m.emission[component];
        case 1:
            return m.ambient[component];
        case 2:
            return m.diffuse[component];
        case 3:
            return m.specular[component];
        default:
            return m.shininess;
    }
}

float& light_field(light& l, std::uint8_t field, std::uint8_t component) {
    const int c4 = component & 3, c3 = component % 3;
    switch (field % 8) {
        case 0:
            return l.ambient[c4];
        case 1:
            return l.diffuse[c4];
        case 2:
            return l.specular[c4];
        case 3:
            return l.position[c4];
        case 4:
            return l.spot_direction[c3];
        case 5:
            return l.spot_exponent;
        case 6:
            return l.spot_cutoff;
        default:
            return l.attenuation[c3];
    }
}

void apply(draft& d, reader& in) {
    switch (in.byte() % 12) {
        case 0: {
            const int e = in.byte() % 16;
            d.s.modelview[e / 4][e % 4] = in.number();
            break;
        }
        case 1: {
            const std::uint8_t b = in.byte();
            material_field((b & 1) ? d.s.back : d.s.front, b) = in.number();
            break;
        }
        case 2:
            if (d.s.lights.size() < fuzz::max_lights) d.s.lights.push_back(light::gl_default(d.s.lights.size()));
            break;
        case 3:
            if (!d.s.lights.empty()) d.s.lights.pop_back();
            break;
        case 4: {
            const std::uint8_t i = in.byte(), field = in.byte(), component = in.byte();
            const float v = in.number();
            if (!d.s.lights.empty()) light_field(d.s.lights[i % d.s.lights.size()], field, component) = v;
            break;
        }
        case 5: {
            const std::uint8_t b = in.byte();
            switch (b % 4) {
                case 0:
                    d.s.light_model.ambient[(b >> 2) & 3] = in.number();
                    break;
                case 1:
                    d.s.light_model.local_viewer = !d.s.light_model.local_viewer;
                    break;
                case 2:
                    d.s.light_model.two_side = !d.s.light_model.two_side;
                    break;
                default:
                    d.s.light_model.color_control = d.s.light_model.color_control == color_control::single_color
                                                        ? color_control::separate_specular_color
                                                        : color_control::single_color;
            }
            break;
        }
        case 6: {
            const std::uint8_t b = in.byte();
            if (b % 16 == 0) {
                d.s.color_material.reset();
            } else {
                d.s.color_material =
                    color_material{static_cast<face>(b % 3), static_cast<color_material_mode>((b / 3) % 5)};
            }
            break;
        }
        case 7: {
            const std::uint8_t b = in.byte();
            if (b & 1) d.s.output.clamp = !d.s.output.clamp;
            if (b & 2) {
                d.s.output.format =
                    d.s.output.format == color_format::float32 ? color_format::unorm8 : color_format::float32;
            }
            break;
        }
        case 8: {
            const std::uint8_t b = in.byte();
            if (b & 1) d.s.normalize = !d.s.normalize;
            if (b & 2) d.s.rescale_normal = !d.s.rescale_normal;
            break;
        }
        case 9:
            d.resize(in.byte() % (max_vertices + 1));
            break;
        case 10:
            d.has_colors = !d.has_colors;
            break;
        default: {
            const std::uint8_t which = in.byte(), index = in.byte();
            const float v = in.number();
            std::vector<float>& a = which % 3 == 0 ? d.positions : which % 3 == 1 ? d.normals : d.colors;
            if (!a.empty()) a[index % a.size()] = v;
        }
    }
}

// ---- LIGHTING.md's rules, stated again -------------------------------------

bool finite(float v) { return std::isfinite(v); }
template <int N>
bool finite(const glm::vec<N, float>& v) {
    for (int i = 0; i < N; ++i) {
        if (!std::isfinite(v[i])) return false;
    }
    return true;
}
bool exponent_ok(float e) { return finite(e) && e >= 0.0f && e <= 128.0f; }
bool all_finite(const float* v, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(v[i])) return false;
    }
    return true;
}

// "" when the rules allow the job, else the first broken rule found.
std::string broken_rule(const job& j) {
    const scene& s = j.scene;
    for (int c = 0; c < 4; ++c) {
        if (!finite(s.modelview[c])) return "a modelview element is not finite";
    }
    if (s.modelview[0][3] != 0.0f || s.modelview[1][3] != 0.0f || s.modelview[2][3] != 0.0f ||
        s.modelview[3][3] == 0.0f) {
        return "the modelview is not affine";
    }
    // Invertible as the lighting uses it: the normal matrix must exist.
    if (!normal_matrix(s.modelview)) return "the modelview is not invertible";
    for (const material* m : {&s.front, &s.back}) {
        if (!finite(m->emission) || !finite(m->ambient) || !finite(m->diffuse) || !finite(m->specular)) {
            return "a material color is not finite";
        }
        if (!exponent_ok(m->shininess)) return "shininess outside [0,128]";
    }
    for (const light& l : s.lights) {
        if (!finite(l.ambient) || !finite(l.diffuse) || !finite(l.specular) || !finite(l.position) ||
            !finite(l.spot_direction) || !finite(l.attenuation)) {
            return "a light vector is not finite";
        }
        if (!exponent_ok(l.spot_exponent)) return "spot exponent outside [0,128]";
        if (!finite(l.spot_cutoff) || !(l.spot_cutoff == 180.0f || (l.spot_cutoff >= 0.0f && l.spot_cutoff <= 90.0f))) {
            return "spot cutoff outside [0,90] and not 180";
        }
        if (l.attenuation.x < 0.0f || l.attenuation.y < 0.0f || l.attenuation.z < 0.0f) return "negative attenuation";
        if (l.attenuation.x == 0.0f && l.attenuation.y == 0.0f && l.attenuation.z == 0.0f) return "attenuation all 0";
    }
    if (!finite(s.light_model.ambient)) return "the scene ambient is not finite";
    if (s.output.format == color_format::unorm8 && !s.output.clamp) return "unorm8 without clamping";
    if (s.color_material.has_value() != j.mesh.has_colors) return "colors without color material, or back";
    const std::size_t n = j.mesh.vertex_count;
    if (!all_finite(j.mesh.position_data(), 3 * n) || !all_finite(j.mesh.normal_data(), 3 * n) ||
        (j.mesh.has_colors && !all_finite(j.mesh.color_data(), 4 * n))) {
        return "a vertex value is not finite";
    }
    return "";
}

// ---- lighting an accepted job ---------------------------------------------------

std::string channel(const char* output, std::size_t i) { return std::string(output) + "[" + std::to_string(i) + "]"; }

void check_colors(const job& j, const lit_colors& c) {
    const scene& s = j.scene;
    const std::size_t n = 4 * j.mesh.vertex_count;
    const std::pair<const char*, const host_buffer*> outputs[] = {{"front", &c.front},
                                                                  {"back", &c.back},
                                                                  {"front_secondary", &c.front_secondary},
                                                                  {"back_secondary", &c.back_secondary}};
    for (const auto& [name, b] : outputs) {
        const bool wanted = std::string_view(name) == "front" || (std::string_view(name) == "back" && s.has_back()) ||
                            (std::string_view(name) == "front_secondary" && s.has_secondary()) ||
                            (std::string_view(name) == "back_secondary" && s.has_back() && s.has_secondary());
        FUZZ_ASSERT(wanted == !b->empty(),
                    std::string("output ") + name + " present where it should not be, or missing");
        if (b->empty() || c.format == color_format::unorm8) continue;
        const bool secondary = std::string_view(name).find("secondary") != std::string_view::npos;
        for (std::size_t i = 0; i < n; ++i) {
            const float v = b->as<float>()[i];
            FUZZ_ASSERT(!std::isnan(v), channel(name, i) + " is NaN");
            if (s.output.clamp)
                FUZZ_ASSERT(v >= 0.0f && v <= 1.0f, channel(name, i) + " is outside [0,1] when clamped");
            if (secondary && i % 4 == 3)
                FUZZ_ASSERT(v == 0.0f, channel(name, i) + ": a secondary color's alpha is not 0");
        }
    }
}

// What JSON makes of a float32 color: infinities become ±FLT_MAX.
float through_json(float v) {
    if (std::isinf(v)) return v > 0 ? FLT_MAX : -FLT_MAX;
    return v;
}

void check_light_response(const job& j, lit_colors&& colors) {
    response r;
    r.id = "7";
    r.op = op_kind::light;
    r.vertices = j.mesh.vertex_count;
    r.stats.device = "reference";
    r.colors = std::move(colors);
    const std::string line = encode_json_response(r);
    const json_text pooled = encode_json_response_pooled(r);
    FUZZ_ASSERT(std::string_view(pooled.buffer.as<char>(), pooled.length) == line,
                "the pooled JSON response differs from the plain one");
    const response back = decode_json_response(std::string_view(line).substr(0, line.size() - 1));
    FUZZ_ASSERT(back.ok && back.colors, "a light response does not read back as one");
    const lit_colors& a = *r.colors;
    const lit_colors& b = *back.colors;
    FUZZ_ASSERT(a.format == b.format && a.vertex_count == b.vertex_count, "format or vertex count changed");
    const std::pair<const host_buffer*, const host_buffer*> pairs[] = {{&a.front, &b.front},
                                                                       {&a.back, &b.back},
                                                                       {&a.front_secondary, &b.front_secondary},
                                                                       {&a.back_secondary, &b.back_secondary}};
    const std::size_t n = 4 * a.vertex_count;
    for (const auto& [x, y] : pairs) {
        FUZZ_ASSERT(x->empty() == y->empty(), "an output appeared or vanished");
        if (x->empty()) continue;
        for (std::size_t i = 0; i < n; ++i) {
            if (a.format == color_format::unorm8) {
                FUZZ_ASSERT(x->as<unsigned char>()[i] == y->as<unsigned char>()[i], "a unorm8 channel changed");
            } else {
                const float want = through_json(x->as<float>()[i]), got = y->as<float>()[i];
                FUZZ_ASSERT(std::bit_cast<std::uint32_t>(want) == std::bit_cast<std::uint32_t>(got),
                            "a float32 channel changed through JSON: " + format_number(want) + " read back as " +
                                format_number(got));
            }
        }
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    reader in(data, size);
    draft d;
    for (int ops = 0; !in.empty() && ops < 256; ++ops) apply(d, in);

    request r;
    r.id = "1";
    r.job = d.build();
    const job& j = *r.job;
    const std::string rule = broken_rule(j);
    try {
        validate(j);
    } catch (const error& e) {
        FUZZ_ASSERT(e.code() == error_code::invalid_argument,
                    "validate threw " + std::string(to_string(e.code())) + ": " + e.what());
        FUZZ_ASSERT(!e.field().empty() && std::strlen(e.what()) > 0, "a validation error without field or message");
        FUZZ_ASSERT(!rule.empty(), "validate refused a job the rules allow: " + e.field() + ": " + e.what());
        return 0;
    }
    FUZZ_ASSERT(rule.empty(), "validate accepted a job the rules refuse: " + rule);

    // Both encodings of the accepted job decode to it.
    const std::string text = encode_json_request(r.id, j);
    const outcome o = fuzz::decode_json_line(std::string_view(text).substr(0, text.size() - 1), true);
    FUZZ_ASSERT(o.accepted, "the JSON encoding of a valid job is refused: " +
                                (o.refused ? std::string(o.refused->field()) + ": " + o.refused->what() : ""));
    const std::string diff = fuzz::difference(r, *o.accepted);
    FUZZ_ASSERT(diff.empty(), "the JSON encoding of a valid job decodes differently: " + diff);
    fuzz::check(o);  // and the binary encoding, from the decoded request

    // The reference lights it within the rules.
    lit_colors colors = lit_colors::allocate(j.scene, j.mesh.vertex_count);
    std::vector<std::uint8_t> ill;
    reference_light(j, colors, &ill);
    FUZZ_ASSERT(ill.size() == j.mesh.vertex_count, "one ill-conditioning flag per vertex");
    check_colors(j, colors);
    check_light_response(j, std::move(colors));
    return 0;
}
