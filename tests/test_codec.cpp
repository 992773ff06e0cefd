// The codec: JSON requests and responses, binary frames and scene files,
// each written and read back bit-exactly, and each malformed frame refused
// with its code and field.
#include <algorithm>
#include <array>
#include <bit>
#include <cfloat>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fflight/binary_frame.hpp"
#include "fflight/job_codec.hpp"
#include "fflight/json_bulk.hpp"
#include "fflight/reference.hpp"
#include "fflight/response_skimmer.hpp"
#include "test_support.hpp"

using namespace fflight;
using Catch::Matchers::Contains;

namespace {

// Values that survive a careless text round trip only by luck.
const float tricky[] = {0.1f,     1e-30f,      -0.0f,       3.4e38f,     -3.4e38f, FLT_MAX,
                        -FLT_MAX, 1.0f / 3.0f, 1.4e-45f,    1e-40f,      FLT_MIN,  0.0f,
                        -1.5f,    16777217.0f, 2.71828182f, 123456.789f, -7e-20f,  0.999999940f};
constexpr std::size_t tricky_count = sizeof tricky / sizeof tricky[0];

float tricky_at(std::size_t i) { return tricky[i % tricky_count]; }

bool same_bits(float a, float b) { return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b); }

template <int N>
bool same_bits(const glm::vec<N, float>& a, const glm::vec<N, float>& b) {
    for (int i = 0; i < N; ++i) {
        if (!same_bits(a[i], b[i])) return false;
    }
    return true;
}

#define CHECK_BITS(a, b)            \
    do {                            \
        INFO(#a " vs " #b);         \
        CHECK(same_bits((a), (b))); \
    } while (0)

void check_same_material(const material& a, const material& b) {
    CHECK_BITS(a.emission, b.emission);
    CHECK_BITS(a.ambient, b.ambient);
    CHECK_BITS(a.diffuse, b.diffuse);
    CHECK_BITS(a.specular, b.specular);
    CHECK_BITS(a.shininess, b.shininess);
}

void check_same_scene(const scene& a, const scene& b) {
    for (int c = 0; c < 4; ++c) CHECK_BITS(a.modelview[c], b.modelview[c]);
    CHECK(a.normalize == b.normalize);
    CHECK(a.rescale_normal == b.rescale_normal);
    check_same_material(a.front, b.front);
    check_same_material(a.back, b.back);
    REQUIRE(a.lights.size() == b.lights.size());
    for (std::size_t i = 0; i < a.lights.size(); ++i) {
        INFO("light " << i);
        const light &x = a.lights[i], &y = b.lights[i];
        CHECK_BITS(x.ambient, y.ambient);
        CHECK_BITS(x.diffuse, y.diffuse);
        CHECK_BITS(x.specular, y.specular);
        CHECK_BITS(x.position, y.position);
        CHECK_BITS(x.spot_direction, y.spot_direction);
        CHECK_BITS(x.spot_exponent, y.spot_exponent);
        CHECK_BITS(x.spot_cutoff, y.spot_cutoff);
        CHECK_BITS(x.attenuation, y.attenuation);
    }
    CHECK_BITS(a.light_model.ambient, b.light_model.ambient);
    CHECK(a.light_model.local_viewer == b.light_model.local_viewer);
    CHECK(a.light_model.two_side == b.light_model.two_side);
    CHECK(a.light_model.color_control == b.light_model.color_control);
    REQUIRE(a.color_material.has_value() == b.color_material.has_value());
    if (a.color_material) {
        CHECK(a.color_material->face == b.color_material->face);
        CHECK(a.color_material->mode == b.color_material->mode);
    }
    CHECK(a.output.clamp == b.output.clamp);
    CHECK(a.output.format == b.output.format);
}

void check_same_floats(const float* a, const float* b, std::size_t n, const char* what) {
    std::size_t mismatches = 0, first = n;
    for (std::size_t i = 0; i < n; ++i) {
        if (!same_bits(a[i], b[i])) {
            if (!mismatches++) first = i;
        }
    }
    INFO(what << ": " << mismatches << " of " << n << " differ, the first at " << first);
    CHECK(mismatches == 0);
}

void check_same_mesh(const mesh& a, const mesh& b) {
    REQUIRE(a.vertex_count == b.vertex_count);
    const std::size_t n = a.vertex_count;
    check_same_floats(a.position_data(), b.position_data(), 3 * n, "positions");
    check_same_floats(a.normal_data(), b.normal_data(), 3 * n, "normals");
    REQUIRE(a.colors.empty() == b.colors.empty());
    if (!a.colors.empty()) check_same_floats(a.color_data(), b.color_data(), 4 * n, "colors");
}

// A valid scene with no field at its default, and awkward floats.
scene busy_scene() {
    scene s;
    s.modelview = glm::mat4(0.1f, 1e-30f, -0.0f, 0.0f,        // column 0
                            0.0f, 3.4e3f, 1.0f / 3.0f, 0.0f,  // column 1
                            -2.5f, 0.0f, 0.7071f, 0.0f,       // column 2
                            1e-20f, -3.4e38f, 42.0f, 1.0f);   // column 3
    s.normalize = true;
    s.rescale_normal = true;
    s.front = {{0.1f, 1e-30f, -0.0f, 1.0f},
               {3.4e38f, 0.2f, 0.3f, 0.4f},
               {0.5f, 0.6f, 0.7f, 0.8f},
               {0.9f, 1.0f, 1.4e-45f, 0.123456789f},
               0.1f};
    s.back = {{0.01f, 0.02f, 0.03f, 0.04f}, {1, 1, 1, 1}, {0.2f, 0.9f, 0.3f, 1}, {1e-10f, 0, 0, 1}, 127.99999f};
    for (std::size_t i = 0; i < 3; ++i) {
        light l = light::gl_default(i);
        const float f = static_cast<float>(i);
        l.ambient = {0.1f * f, 1e-30f, -0.0f, 1.0f};
        l.diffuse = {0.3f, 0.6f + f, 0.9f, 1.0f};
        l.specular = {3.4e38f, 0.0f, 0.5f, 0.25f};
        l.position = {1.0f + f, -2.0f, 0.1f, i == 1 ? 0.0f : 1.0f};
        l.spot_direction = {0.1f, -0.0f, -1.0f};
        l.spot_exponent = 0.1f + f;
        l.spot_cutoff = i == 0 ? 180.0f : i == 1 ? 90.0f : 12.345f;
        l.attenuation = {0.1f, 1e-30f, i == 2 ? 0.0f : 0.3f};
        s.lights.push_back(l);
    }
    s.light_model.ambient = {0.05f, 0.1f, 0.15f, 0.999999940f};
    s.light_model.local_viewer = true;
    s.light_model.two_side = true;
    s.light_model.color_control = color_control::separate_specular_color;
    s.color_material = color_material{face::back, color_material_mode::specular};
    s.output.clamp = true;
    s.output.format = color_format::unorm8;
    return s;
}

job make_job(const scene& s, std::size_t vertices) {
    job j;
    j.scene = s;
    j.mesh = mesh::allocate(vertices, s.color_material.has_value());
    for (std::size_t i = 0; i < 3 * vertices; ++i) {
        j.mesh.position_data()[i] = tricky_at(i);
        j.mesh.normal_data()[i] = tricky_at(i + 5);
    }
    if (s.color_material) {
        for (std::size_t i = 0; i < 4 * vertices; ++i) j.mesh.color_data()[i] = tricky_at(i + 11);
    }
    return j;
}

request decode(std::string_view text, const decode_limits& limits = {}) {
    std::string id = "null";
    return decode_json_request(text, false, limits, id);
}

template <class F>
std::optional<error> error_of(F&& f) {
    try {
        f();
    } catch (const error& e) {
        return e;
    }
    return std::nullopt;
}

#define CHECK_ERROR(expr, code_, field_, contains_)                            \
    do {                                                                       \
        const std::optional<error> e_ = error_of([&] { (void)(expr); });       \
        INFO(#expr);                                                           \
        REQUIRE(e_.has_value());                                               \
        INFO("message: " << e_->what());                                       \
        CHECK(to_string(e_->code()) == to_string(code_));                      \
        CHECK(e_->field() == std::string(field_));                             \
        CHECK_THAT(std::string(e_->what()), Contains(std::string(contains_))); \
    } while (0)

// ---- binary frames ---------------------------------------------------------

struct parsed_frame {
    binary::header header;
    std::vector<binary::section> sections;
    std::string envelope;
};

parsed_frame parse_head(const std::string& head) {
    REQUIRE(head.size() >= binary::header_bytes);
    parsed_frame f;
    const auto* bytes = reinterpret_cast<const unsigned char*>(head.data());
    f.header = binary::parse_header(std::span<const unsigned char, binary::header_bytes>(bytes, binary::header_bytes));
    const std::size_t table = f.header.section_count * binary::section_entry_bytes;
    REQUIRE(head.size() == binary::header_bytes + table + f.header.envelope_bytes);
    f.sections = binary::parse_sections(std::span<const unsigned char>(bytes + binary::header_bytes, table),
                                        f.header.section_count);
    f.envelope = head.substr(binary::header_bytes + table);
    return f;
}

// A 16-byte header with the given fields.
std::array<unsigned char, binary::header_bytes> header_bytes(const char* magic, std::uint16_t version,
                                                             std::uint16_t sections, std::uint32_t envelope,
                                                             std::uint32_t flags) {
    std::array<unsigned char, binary::header_bytes> h{};
    std::memcpy(h.data(), magic, 4);
    h[4] = static_cast<unsigned char>(version & 0xff);
    h[5] = static_cast<unsigned char>(version >> 8);
    h[6] = static_cast<unsigned char>(sections & 0xff);
    h[7] = static_cast<unsigned char>(sections >> 8);
    for (int i = 0; i < 4; ++i) {
        h[8 + i] = static_cast<unsigned char>(envelope >> (8 * i));
        h[12 + i] = static_cast<unsigned char>(flags >> (8 * i));
    }
    return h;
}

binary::header parse(const std::array<unsigned char, binary::header_bytes>& h) {
    return binary::parse_header(std::span<const unsigned char, binary::header_bytes>(h));
}

// What a server does with a binary request: check the table, receive the
// sections into a mesh, decode the envelope.
request receive_binary(const binary_message& m, const decode_limits& limits = {}) {
    const parsed_frame f = parse_head(m.head);
    const binary_layout layout = check_binary_request(f.sections, limits);
    mesh received = mesh::allocate(layout.vertices, layout.colors);
    REQUIRE(m.sections.size() == f.sections.size());
    for (std::size_t i = 0; i < f.sections.size(); ++i) {
        REQUIRE(m.sections[i].size() == f.sections[i].bytes);
        std::byte* dst = f.sections[i].kind == binary::section_kind::positions ? received.positions.data()
                         : f.sections[i].kind == binary::section_kind::normals ? received.normals.data()
                                                                               : received.colors.data();
        if (!m.sections[i].empty()) std::memcpy(dst, m.sections[i].data(), m.sections[i].size());
    }
    std::string id = "null";
    return decode_binary_request(f.envelope, std::move(received), limits, id);
}

binary::section sec(binary::section_kind k, std::uint64_t bytes,
                    binary::section_format f = binary::section_format::float32) {
    return {k, f, bytes};
}

// ---- responses --------------------------------------------------------------

response light_response(const scene& s, std::size_t vertices) {
    response r;
    r.id = "\"r-1\"";
    r.op = op_kind::light;
    r.vertices = vertices;
    r.stats = {12, 85, 3, "opencl:some device"};
    lit_colors c = lit_colors::allocate(s, vertices);
    host_buffer* outs[] = {&c.front, &c.back, &c.front_secondary, &c.back_secondary};
    for (std::size_t k = 0; k < 4; ++k) {
        if (outs[k]->empty()) continue;
        for (std::size_t i = 0; i < 4 * vertices; ++i) {
            if (c.format == color_format::float32) {
                outs[k]->as<float>()[i] = tricky_at(i + 3 * k);
            } else {
                outs[k]->as<unsigned char>()[i] = static_cast<unsigned char>((i * 37 + k * 101) % 256);
            }
        }
    }
    r.colors = std::move(c);
    return r;
}

void check_same_colors(const lit_colors& a, const lit_colors& b) {
    REQUIRE(a.format == b.format);
    REQUIRE(a.vertex_count == b.vertex_count);
    const host_buffer* xs[] = {&a.front, &a.back, &a.front_secondary, &a.back_secondary};
    const host_buffer* ys[] = {&b.front, &b.back, &b.front_secondary, &b.back_secondary};
    const std::size_t bytes = a.vertex_count * lit_colors::bytes_per_vertex(a.format);
    for (int k = 0; k < 4; ++k) {
        INFO("output " << k);
        REQUIRE(xs[k]->empty() == ys[k]->empty());
        if (!xs[k]->empty()) CHECK(std::memcmp(xs[k]->data(), ys[k]->data(), bytes) == 0);
    }
}

}  // namespace

// ---- JSON requests -------------------------------------------------------------

TEST_CASE("a JSON request round-trips bit-exactly", "[protocol]") {
    SECTION("a scene with every field set and awkward floats") {
        const job j = make_job(busy_scene(), 37);
        const std::string text = encode_json_request("17", j);
        CHECK(text.back() == '\n');
        CHECK(text.find('\n') == text.size() - 1);
        const request r = decode(text);
        CHECK(r.id == "17");
        CHECK(r.op == op_kind::light);
        REQUIRE(r.job);
        check_same_scene(j.scene, r.job->scene);
        check_same_mesh(j.mesh, r.job->mesh);
    }
    SECTION("a default scene without color material") {
        scene s;
        s.lights = {light::gl_default(0), light::gl_default(1)};
        const job j = make_job(s, 5);
        const request r = decode(encode_json_request("\"x\"", j));
        REQUIRE(r.job);
        check_same_scene(j.scene, r.job->scene);
        check_same_mesh(j.mesh, r.job->mesh);
        CHECK(!r.job->scene.color_material);
        CHECK(r.job->mesh.colors.empty());
    }
    SECTION("an empty mesh and no lights") {
        const job j = make_job(scene{}, 0);
        const request r = decode(encode_json_request("0", j));
        REQUIRE(r.job);
        CHECK(r.job->mesh.vertex_count == 0);
        CHECK(r.job->scene.lights.empty());
    }
    SECTION("-0.0 keeps its sign in the bulk arrays") {
        // (An integer "-0" is the integer 0: the encoder writes "-0.0".)
        const request r = decode(R"({"mesh":{"positions":[-0.0,-0e0,-0.0e5],"normals":[0,-0.0,1]}})");
        for (int i = 0; i < 3; ++i) CHECK(std::signbit(r.job->mesh.position_data()[i]));
        CHECK(!std::signbit(r.job->mesh.normal_data()[0]));
        CHECK(std::signbit(r.job->mesh.normal_data()[1]));
    }
}

// ---- big JSON jobs: json_bulk's fast path ----------------------------------

namespace {

// A big job's text with its arrays written by hand: `numbers(i)` is the i-th
// number's text, for positions (3 a vertex) then normals then colors.
std::string big_job_text(std::size_t vertices, const std::function<std::string(std::size_t)>& number,
                         bool colors = false, const std::string& mesh_extra = "", const std::string& job_extra = "") {
    std::string t = R"({"id":7,"op":"light")" + job_extra + R"(,"mesh":{"positions":[)";
    std::size_t k = 0;
    const auto array = [&](std::size_t n) {
        for (std::size_t i = 0; i < n; ++i) t += (i ? "," : "") + number(k++);
        t += "]";
    };
    array(3 * vertices);
    t += R"(,"normals":[)";
    array(3 * vertices);
    if (colors) {
        t += R"(,"colors":[)";
        array(4 * vertices);
    }
    t += mesh_extra + "}";
    if (colors) t += R"(,"color_material":{"face":"front_and_back","mode":"ambient_and_diffuse"})";
    return t + "}";
}

// Every float of a decoded mesh against the correctly rounded value of its
// text (strtod, then float: the codec's rule), bit for bit; an integer
// literal is an integer, so "-0" is 0 (as simdjson reads it).
void check_mesh_reads(const mesh& m, std::size_t vertices, const std::function<std::string(std::size_t)>& number,
                      bool colors) {
    REQUIRE(m.vertex_count == vertices);
    std::size_t k = 0, bad = 0;
    const auto check = [&](const float* data, std::size_t n) {
        for (std::size_t i = 0; i < n; ++i, ++k) {
            const std::string text = number(k);
            const bool integer = text.find_first_of(".eE") == std::string::npos;
            const float expected = integer && std::strtod(text.c_str(), nullptr) == 0.0
                                       ? 0.0f
                                       : static_cast<float>(std::strtod(text.c_str(), nullptr));
            if (!same_bits(data[i], expected) && bad++ < 5) {
                FAIL_CHECK("number " << k << " \"" << text << "\" read as " << data[i] << ", expected " << expected);
            }
        }
    };
    check(m.position_data(), 3 * vertices);
    check(m.normal_data(), 3 * vertices);
    if (colors) check(m.color_data(), 4 * vertices);
    CHECK(bad == 0);
}

}  // namespace

TEST_CASE("a big JSON job takes the fast path and reads back bit-exactly", "[protocol][bulk]") {
    SECTION("the encoder's text, awkward floats and every field") {
        const job j = make_job(busy_scene(), 5000);
        const std::string text = encode_json_request("17", j);
        REQUIRE(text.size() > 100000);
        CHECK(json_bulk::split_mesh(text, 1u << 24).has_value());  // the fast path, not the DOM
        const request r = decode(text);
        REQUIRE(r.job);
        check_same_scene(j.scene, r.job->scene);
        check_same_mesh(j.mesh, r.job->mesh);
    }
    SECTION("one-digit numbers: a comma at the same place of every 16 bytes, counted past 255") {
        const auto zero = [](std::size_t i) { return std::string(1, static_cast<char>('0' + i % 10)); };
        const std::string text = big_job_text(20000, zero);
        REQUIRE(json_bulk::split_mesh(text, 1u << 24).has_value());
        const request r = decode(text);
        REQUIRE(r.job);
        check_mesh_reads(r.job->mesh, 20000, zero, false);
    }
    SECTION("random floats in shortest, 9-digit and %f form") {
        std::mt19937 rng(1214);
        std::uniform_real_distribution<float> unit(-3.0f, 3.0f);
        std::vector<std::string> texts(60000);
        char buf[64];
        for (std::size_t i = 0; i < texts.size(); ++i) {
            const float x =
                i % 5 == 4 ? std::bit_cast<float>(static_cast<std::uint32_t>(rng()) & 0xBFFFFFFFu) : unit(rng);
            if (i % 3 == 0)
                std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(x));
            else if (i % 3 == 1)
                std::snprintf(buf, sizeof buf, "%.*f", static_cast<int>(1 + rng() % 15), static_cast<double>(x));
            else
                *std::to_chars(buf, buf + 63, x).ptr = '\0';
            texts[i] = std::isfinite(x) ? buf : "0.5";
        }
        const auto number = [&](std::size_t i) { return texts[i]; };
        const std::string text = big_job_text(6000, number, true);
        REQUIRE(json_bulk::split_mesh(text, 1u << 24).has_value());
        const request r = decode(text);
        REQUIRE(r.job);
        check_mesh_reads(r.job->mesh, 6000, number, true);
    }
    SECTION("numbers in every JSON form, spaced out, the mesh before the rest, normals first") {
        // Integers, "-0" (the integer 0), exponents, long fractions, leading
        // zeros in fractions, more than 19 digits, denormals (integers past
        // 2^53 are left to the DOM: below).
        const std::vector<std::string> forms = {"0",
                                                "-0",
                                                "-0.0",
                                                "1",
                                                "-17",
                                                "0.5",
                                                "-2.4137583",
                                                "3.0e0",
                                                "1E5",
                                                "-1e-5",
                                                "2.5E+3",
                                                "0.000001234",
                                                "123456.789",
                                                "9007199254740992",
                                                "0.1000000000000000055511151231257827",
                                                "1234567890123456789.0123",
                                                "1.17549435e-38",
                                                "1e-40",
                                                "3.4028234e38",
                                                "-0e-0",
                                                "0.70710677",
                                                "1.0000001",
                                                "99999999.5",
                                                "7.006492e-46"};
        const auto number = [&](std::size_t i) { return forms[i % forms.size()]; };
        const std::size_t n = 3000;
        const std::string gap = " \t\r\n ";
        const auto array = [&](std::size_t first, std::size_t count) {
            std::string t = "[" + gap;
            for (std::size_t i = 0; i < count; ++i) t += (i ? gap + "," + gap : "") + number(first + i);
            return t + gap + "]";
        };
        // normals (numbers 3n..6n), positions (0..3n), colors (6n..10n)
        const std::string text =
            "{" + gap + R"("mesh")" + gap + ":" + gap + "{" + gap + R"("normals":)" + array(3 * n, 3 * n) + "," + gap +
            R"("positions" :)" + array(0, 3 * n) + "," + R"("colors":)" + array(6 * n, 4 * n) + gap + "}" + gap + "," +
            R"("id":7,"op":"light","color_material":{"face":"front","mode":"diffuse"})" + gap + "}" + gap;
        REQUIRE(json_bulk::split_mesh(text, 1u << 24).has_value());
        const request r = decode(text);
        REQUIRE(r.job);
        CHECK(r.id == "7");
        CHECK(r.job->scene.color_material.has_value());
        check_mesh_reads(r.job->mesh, n, number, true);
    }
}

TEST_CASE("json_bulk reads each JSON number as simdjson's DOM does, and refuses what is not one", "[protocol][bulk]") {
    // As in an array: ']' after the number (and enough of the array's text
    // after it for the 8-byte reads of the plain shape, or not).
    const auto read = [](const std::string& text, double& value) {
        for (const std::size_t after : {std::size_t{32}, std::size_t{1}}) {
            const std::string padded = text + std::string(after, ']');
            const char* p = padded.data();
            double v;
            const bool ok =
                json_bulk::parse_number(p, padded.data() + padded.size() - 1, v) && p == padded.data() + text.size();
            if (after == 32) {
                value = v;
                if (!ok) return false;
            } else if (!ok || std::bit_cast<std::uint64_t>(v) != std::bit_cast<std::uint64_t>(value)) {
                FAIL_CHECK(text << ": the short and the long read differ");
            }
        }
        return true;
    };
    SECTION("forms and edges against strtod") {
        for (const char* t : {"0", "-0.0", "0.5", "-2.4137583", "1e22", "1e23", "4.9e-324", "2.2250738585072014e-308",
                              "1.7976931348623157e308", "0.30000000000000004", "9007199254740992.0",
                              "1.00000000000000011102230246251565404236316680908203125", "0.000000000000000000001",
                              "99999999999999999999e-5", "7.0e-10", "1E+2", "-1e-2"}) {
            INFO(t);
            double v = 0;
            REQUIRE(read(t, v));
            CHECK(std::bit_cast<std::uint64_t>(v) == std::bit_cast<std::uint64_t>(std::strtod(t, nullptr)));
        }
        double v = 1;
        REQUIRE(read("-0", v));  // an integer: 0, not -0.0, as simdjson reads it
        CHECK(!std::signbit(v));
        CHECK(v == 0.0);
    }
    SECTION("random doubles and floats in %g, %e, %f and shortest form") {
        std::mt19937_64 rng(20261214);
        char buf[64];
        std::size_t checked = 0;
        for (int i = 0; i < 200000; ++i) {
            const std::uint64_t bits = rng();
            double x;
            if (i % 3 == 0) {
                x = std::bit_cast<float>(static_cast<std::uint32_t>(bits));
            } else if (i % 3 == 1) {
                x = std::bit_cast<double>(bits);
            } else {
                x = std::ldexp(static_cast<double>(bits >> 11), -static_cast<int>(rng() % 64)) * (rng() & 1 ? 1 : -1);
            }
            if (!std::isfinite(x)) continue;
            const int precision = 1 + static_cast<int>(rng() % 19);
            switch (rng() % 4) {
                case 0:
                    std::snprintf(buf, sizeof buf, "%.*g", precision, x);
                    break;
                case 1:
                    std::snprintf(buf, sizeof buf, "%.*e", precision, x);
                    break;
                case 2:
                    if (std::fabs(x) > 1e20) continue;
                    std::snprintf(buf, sizeof buf, "%.*f", precision % 12, x);
                    break;
                default:
                    *std::to_chars(buf, buf + 63, static_cast<float>(x)).ptr = '\0';
            }
            if (std::strchr(buf, 'n') || std::strchr(buf, 'i')) continue;  // inf, nan
            const std::string t = buf;
            if (t.find_first_of(".eE") == std::string::npos) continue;  // integers: below
            double v;
            if (!read(t, v)) {
                // Only values out of double's range are left to simdjson.
                const double r = std::strtod(t.c_str(), nullptr);
                CHECK((r == 0.0 || std::fabs(r) < DBL_MIN || std::isinf(r)));
                continue;
            }
            if (std::bit_cast<std::uint64_t>(v) != std::bit_cast<std::uint64_t>(std::strtod(t.c_str(), nullptr))) {
                FAIL_CHECK(t << " read as " << v);
            }
            ++checked;
        }
        CHECK(checked > 150000);
    }
    SECTION("integers: exact up to 2^53, the rest left to simdjson") {
        double v;
        REQUIRE(read("9007199254740992", v));
        CHECK(v == 9007199254740992.0);
        CHECK(!read("9007199254740993", v));
        CHECK(!read("123456789012345678901", v));
        REQUIRE(read("-42", v));
        CHECK(v == -42.0);
    }
    SECTION("what is not a JSON number") {
        for (const char* t : {"", "-", "+1", "01", "-01", "1.", ".5", "1e", "1e+", "--1", "0x10", "Infinity", "NaN",
                              "1.e5", "00", "-.5", "e5", "1.5e-"}) {
            INFO('"' << t << '"');
            double v;
            CHECK(!read(t, v));
        }
    }
}

TEST_CASE("a big JSON job that is anything but plain is read whole, with the same errors", "[protocol][bulk]") {
    const auto plain = [](std::size_t i) { return std::to_string(static_cast<double>(i % 97) / 16.0); };
    const std::size_t n = 4000;  // well over the fast path's 16 KiB
    const std::string good = big_job_text(n, plain);
    REQUIRE(json_bulk::split_mesh(good, 1u << 24).has_value());
    const auto with = [&](std::size_t at, const std::string& text) {
        // The number at `at` (of positions then normals) replaced by `text`.
        return big_job_text(n, [&](std::size_t i) { return i == at ? text : plain(i); });
    };
    SECTION("a bad element names its index") {
        const std::string t = with(3 * n - 1, "\"x\"");
        CHECK(!json_bulk::split_mesh(t, 1u << 24));
        CHECK_ERROR(decode(t), error_code::invalid_argument, "mesh.positions[11999]",
                    "expected a number, got a string");
        CHECK_ERROR(decode(with(3 * n + 5, "[1]")), error_code::invalid_argument, "mesh.normals[5]",
                    "expected a number, got an array");
        CHECK_ERROR(decode(with(7, "1e39")), error_code::invalid_argument, "mesh.positions[7]",
                    "beyond float32's finite range");
        CHECK_ERROR(decode(with(8, "1e400")), error_code::parse_error, "", "invalid JSON");
        CHECK_ERROR(decode(with(9, "01")), error_code::parse_error, "", "invalid JSON");
    }
    SECTION("counts that disagree, limits, unknown and repeated members") {
        std::string short_normals = good;
        const std::size_t first = short_normals.find(R"(],"normals":[)") + 13;
        short_normals.erase(first, short_normals.find(',', first) + 1 - first);  // its first number
        CHECK_ERROR(decode(short_normals), error_code::invalid_argument, "mesh.normals",
                    "11999 numbers, but positions has 4000 vertices: expected 12000");
        decode_limits small;
        small.max_vertices = 1000;
        CHECK_ERROR(decode(good, small), error_code::too_large, "mesh.positions",
                    "4000 vertices is over the limit of 1000");
        CHECK_ERROR(decode(big_job_text(n, plain, false, R"(,"uvs":[0,1])")), error_code::invalid_argument, "mesh.uvs",
                    "unknown field");
        CHECK_ERROR(decode(big_job_text(n, plain, false, "", R"(,"lights":[{"spot_cutoff":100}])")),
                    error_code::invalid_argument, "lights[0].spot_cutoff", "");
        CHECK_ERROR(decode(good + "x"), error_code::parse_error, "", "invalid JSON");
        std::string health = good;
        health.replace(health.find(R"("light")"), 7, R"("health")");
        CHECK_ERROR(decode(health), error_code::invalid_argument, "mesh", "takes no job fields");
    }
    SECTION("what the fast path leaves to the DOM still decodes") {
        // An escaped key, and a repeated mesh (the last one counts, as simdjson iterates).
        std::string escaped = good;
        escaped.replace(escaped.find(R"("mesh")"), 6, R"("m\u0065sh")");
        CHECK(!json_bulk::split_mesh(escaped, 1u << 24));
        const request r = decode(escaped);
        REQUIRE(r.job);
        check_mesh_reads(r.job->mesh, n, plain, false);
        // An integer past 2^53: simdjson's int64, then a double.
        const auto big = [&](std::size_t i) { return i == 5 ? std::string("9007199254740993") : plain(i); };
        const std::string big_integer = big_job_text(n, big);
        CHECK(!json_bulk::split_mesh(big_integer, 1u << 24));
        const request b = decode(big_integer);
        REQUIRE(b.job);
        check_mesh_reads(b.job->mesh, n, big, false);
    }
}

TEST_CASE("a big JSON response's colors take the fast path and read back bit-exactly", "[protocol][bulk]") {
    scene s;
    s.light_model.two_side = true;
    s.light_model.color_control = color_control::separate_specular_color;
    const response r = light_response(s, 3000);
    const std::string line = encode_json_response(r);
    REQUIRE(line.size() > 100000);
    CHECK(json_bulk::split_colors(line).has_value());
    const response d = decode_json_response(line);
    CHECK(d.ok);
    CHECK(d.id == r.id);
    CHECK(d.vertices == 3000);
    CHECK(d.stats.batch_size == 3);
    REQUIRE(d.colors);
    check_same_colors(*r.colors, *d.colors);

    scene s8 = s;  // unorm8: integers, read whole by the DOM
    s8.output.format = color_format::unorm8;
    const response bytes = light_response(s8, 3000);
    const response db = decode_json_response(encode_json_response(bytes));
    REQUIRE(db.colors);
    CHECK(db.colors->format == color_format::unorm8);
    check_same_colors(*bytes.colors, *db.colors);
}

TEST_CASE("append_json_floats writes shortest round-trip text and ±FLT_MAX for infinities", "[protocol]") {
    std::string out;
    const float v[] = {1.0f, 0.5f, 0.1f, -0.0f};
    append_json_floats(out, v, 4);
    CHECK(out == "[1,0.5,0.1,-0.0]");
    out = "x";
    append_json_floats(out, v, 0);
    CHECK(out == "x[]");
    const float inf[] = {std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity()};
    out.clear();
    append_json_floats(out, inf, 2);
    const auto parsed = nlohmann::json::parse(out);
    CHECK(static_cast<float>(parsed[0].get<double>()) == FLT_MAX);
    CHECK(static_cast<float>(parsed[1].get<double>()) == -FLT_MAX);

    // Repeats within a lane of four (a color's alpha, say) are copied from
    // the lane's last text: long and short texts, repeated and not, zeros of
    // both signs and infinities, against each value written on its own.
    const float lane_values[] = {
        0.8f, -1.17549435e-38f, 0.0f, -0.0f, 1.0f, 3.4028235e38f, 1e-7f, std::numeric_limits<float>::infinity(), 0.25f};
    std::vector<float> rgba;
    std::string expected = "[";
    for (std::size_t i = 0; i < 400; ++i) {
        const float x = lane_values[(i % 4 == 3 ? 0 : (i * i / 7) % 3 == 0 ? i / 4 : i / 8) % std::size(lane_values)];
        rgba.push_back(x);
        std::string one;
        append_json_floats(one, &x, 1);
        expected += (i ? "," : "") + one.substr(1, one.size() - 2);
    }
    expected += "]";
    out.clear();
    append_json_floats(out, rgba.data(), rgba.size());
    CHECK(out == expected);
}

TEST_CASE("simple requests encode and decode", "[protocol]") {
    for (op_kind op : {op_kind::health, op_kind::info, op_kind::stats}) {
        const std::string text = encode_simple_request("5", op);
        INFO(text);
        CHECK(text.back() == '\n');
        const request r = decode(text);
        CHECK(r.op == op);
        CHECK(r.id == "5");
        CHECK(r.job == nullptr);
    }
}

TEST_CASE("the id is echoed verbatim", "[protocol]") {
    const char* ids[] = {"17",
                         "0",
                         "-3",
                         "18446744073709551615",
                         "-9223372036854775808",
                         "2.5",
                         "-0.125",
                         "1e+300",
                         R"("abc")",
                         R"("")",
                         R"("with \"quotes\", a \\ backslash, a \/ slash and a\nnewline\t")",
                         R"("\u00e9t\u00e9 \ud83d\ude00 \u0001")",
                         "\"\xc3\xa9t\xc3\xa9 \xe2\x9c\x93\""};
    for (const char* id : ids) {
        INFO("id " << id);
        const request r = decode(encode_simple_request(id, op_kind::health));
        const nlohmann::json sent = nlohmann::json::parse(id);
        CHECK(nlohmann::json::parse(r.id) == sent);
        response out;
        out.id = r.id;
        out.op = r.op;
        out.body = health_status{true, true, "ready"};
        const std::string line = encode_json_response(out);
        const nlohmann::json back = nlohmann::json::parse(line);
        CHECK(back["id"] == sent);
        CHECK(back["id"].type() == sent.type());
        CHECK(decode_json_response(line).id == r.id);
    }
    SECTION("plain ids come back as the same text") {
        for (const char* id : {"17", "-3", R"("abc")", R"("a b-c_d.e")", "123456789012"}) {
            INFO("id " << id);
            const request r = decode(std::string(R"({"op":"health","id":)") + id + "}");
            CHECK(r.id == id);
            response out;
            out.id = r.id;
            out.body = health_status{};
            out.op = op_kind::health;
            CHECK(encode_json_response(out).rfind(std::string("{\"id\":") + id + ",", 0) == 0);
        }
    }
    SECTION("an id in a failing request is echoed in the error") {
        std::string id = "null";
        CHECK_THROWS(decode_json_request(R"({"id":"e\u00e9","op":"bogus"})", false, {}, id));
        CHECK(nlohmann::json::parse(id) == "e\xc3\xa9");
    }
}

// ---- JSON responses -----------------------------------------------------------

TEST_CASE("light responses round-trip through JSON", "[protocol]") {
    SECTION("float32, all four outputs") {
        scene s;
        s.light_model.two_side = true;
        s.light_model.color_control = color_control::separate_specular_color;
        const response r = light_response(s, 6);
        const std::string line = encode_json_response(r);
        CHECK(line.back() == '\n');
        CHECK(line.find('\n') == line.size() - 1);
        const nlohmann::json j = nlohmann::json::parse(line);
        CHECK(j["ok"] == true);
        CHECK(j["front"].size() == 24);
        CHECK(j["back"].size() == 24);
        CHECK(j["front_secondary"].size() == 24);
        CHECK(j["back_secondary"].size() == 24);
        CHECK(j["stats"]["device"] == "opencl:some device");
        CHECK(j["stats"]["vertices"] == 6);
        CHECK(!j.contains("format"));
        const response d = decode_json_response(line);
        CHECK(d.ok);
        CHECK(d.op == op_kind::light);
        CHECK(d.id == r.id);
        CHECK(d.vertices == 6);
        CHECK(d.stats.device == r.stats.device);
        CHECK(d.stats.queue_us == 12);
        CHECK(d.stats.compute_us == 85);
        CHECK(d.stats.batch_size == 3);
        REQUIRE(d.colors);
        check_same_colors(*r.colors, *d.colors);
    }
    SECTION("float32, front only") {
        const response r = light_response(scene{}, 3);
        const std::string line = encode_json_response(r);
        const nlohmann::json j = nlohmann::json::parse(line);
        CHECK(!j.contains("back"));
        CHECK(!j.contains("front_secondary"));
        CHECK(!j.contains("back_secondary"));
        const response d = decode_json_response(line);
        REQUIRE(d.colors);
        check_same_colors(*r.colors, *d.colors);
    }
    SECTION("unorm8") {
        scene s;
        s.output.format = color_format::unorm8;
        s.light_model.two_side = true;
        const response r = light_response(s, 70);
        const std::string line = encode_json_response(r);
        const nlohmann::json j = nlohmann::json::parse(line);
        CHECK(j["format"] == "unorm8");
        REQUIRE(j["front"].size() == 280);
        for (const auto& v : j["front"]) CHECK((v.is_number_unsigned() && v.get<unsigned>() <= 255));
        const response d = decode_json_response(line);
        REQUIRE(d.colors);
        CHECK(d.colors->format == color_format::unorm8);
        check_same_colors(*r.colors, *d.colors);
    }
    SECTION("no vertices: the outputs the scene asks for are still there, empty") {
        scene s;
        s.light_model.two_side = true;
        s.light_model.color_control = color_control::separate_specular_color;
        const response r = light_response(s, 0);
        const std::string line = encode_json_response(r);
        const nlohmann::json j = nlohmann::json::parse(line);
        for (const char* name : {"front", "back", "front_secondary", "back_secondary"}) {
            INFO(name);
            REQUIRE(j.contains(name));
            CHECK(j[name] == nlohmann::json::array());
        }
        const response d = decode_json_response(line);
        REQUIRE(d.colors);
        CHECK(d.colors->vertex_count == 0);
        CHECK(!d.colors->back.empty());
        CHECK(!d.colors->back_secondary.empty());

        const binary_message m = encode_binary_response(r);
        const parsed_frame f = parse_head(m.head);
        REQUIRE(f.sections.size() == 4);
        for (const auto& sct : f.sections) CHECK(sct.bytes == 0);
    }
}

TEST_CASE("the pooled JSON encoding is byte-for-byte the string encoding", "[protocol]") {
    for (const color_format format : {color_format::float32, color_format::unorm8}) {
        for (const std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{4097}}) {
            scene s;
            s.output.format = format;
            s.output.clamp = format == color_format::unorm8;
            s.light_model.two_side = true;
            s.light_model.color_control = color_control::separate_specular_color;
            response r = light_response(s, n);
            if (n > 0 && format == color_format::float32) {
                r.colors->front.as<float>()[0] = std::numeric_limits<float>::infinity();
                r.colors->back.as<float>()[1] = -1.17549435e-38f;
            }
            INFO("vertices " << n << ", format " << static_cast<int>(format));
            const std::string line = encode_json_response(r);
            const json_text pooled = encode_json_response_pooled(r);
            const auto bytes = pooled.bytes();
            REQUIRE(bytes.size() == line.size());
            CHECK(std::memcmp(bytes.data(), line.data(), line.size()) == 0);
        }
    }
    SECTION("errors and other ops too") {
        const response e = response::failure(
            "7", op_kind::light, error(error_code::invalid_argument, "lights[3].spot_cutoff", "95 is outside [0,90]"));
        const json_text pooled = encode_json_response_pooled(e);
        const std::string line = encode_json_response(e);
        REQUIRE(pooled.bytes().size() == line.size());
        CHECK(std::memcmp(pooled.bytes().data(), line.data(), line.size()) == 0);
    }
}

TEST_CASE("unclamped infinities are written as ±FLT_MAX", "[protocol]") {
    scene s;
    s.output.clamp = false;
    response r = light_response(s, 2);
    float* f = r.colors->front.as<float>();
    f[0] = std::numeric_limits<float>::infinity();
    f[1] = -std::numeric_limits<float>::infinity();
    f[2] = 7.5f;
    const std::string line = encode_json_response(r);
    const nlohmann::json j = nlohmann::json::parse(line);  // valid JSON: no "inf"
    CHECK(static_cast<float>(j["front"][0].get<double>()) == FLT_MAX);
    CHECK(static_cast<float>(j["front"][1].get<double>()) == -FLT_MAX);
    const response d = decode_json_response(line);
    REQUIRE(d.colors);
    CHECK(d.colors->front.as<float>()[0] == FLT_MAX);
    CHECK(d.colors->front.as<float>()[1] == -FLT_MAX);
    CHECK(d.colors->front.as<float>()[2] == 7.5f);
}

TEST_CASE("error responses round-trip through JSON", "[protocol]") {
    for (error_code c : {error_code::parse_error, error_code::invalid_argument, error_code::too_large, error_code::busy,
                         error_code::unavailable, error_code::internal}) {
        INFO(to_string(c));
        const response r = response::failure(
            "\"q\"", op_kind::light, error(c, "lights[3].spot_cutoff", "95 is outside [0,90] \"quoted\" \xc3\xa9\n"));
        const std::string line = encode_json_response(r);
        CHECK(line.find('\n') == line.size() - 1);
        const nlohmann::json j = nlohmann::json::parse(line);
        CHECK(j["ok"] == false);
        CHECK(j["error"]["code"] == std::string(to_string(c)));
        CHECK(j["error"]["field"] == "lights[3].spot_cutoff");
        const response d = decode_json_response(line);
        CHECK(!d.ok);
        CHECK(d.id == "\"q\"");
        CHECK(d.code == c);
        CHECK(d.field == "lights[3].spot_cutoff");
        CHECK(d.message == "95 is outside [0,90] \"quoted\" \xc3\xa9\n");
    }
    SECTION("without a field, none is written") {
        const response r = response::failure("null", op_kind::light, error(error_code::busy, "", "retry later"));
        const std::string line = encode_json_response(r);
        const nlohmann::json j = nlohmann::json::parse(line);
        CHECK(j["id"].is_null());
        CHECK(!j["error"].contains("field"));
        const response d = decode_json_response(line);
        CHECK(d.field.empty());
        CHECK(d.code == error_code::busy);
        CHECK(d.message == "retry later");
    }
}

TEST_CASE("health, info and stats responses round-trip through JSON", "[protocol]") {
    SECTION("health") {
        response r;
        r.id = "1";
        r.op = op_kind::health;
        r.body = health_status{true, false, "starting"};
        const std::string line = encode_json_response(r);
        const nlohmann::json j = nlohmann::json::parse(line);
        CHECK(j["live"] == true);
        CHECK(j["ready"] == false);
        const response d = decode_json_response(line);
        CHECK(d.ok);
        CHECK(d.op == op_kind::health);
        const auto* h = std::get_if<health_status>(&d.body);
        REQUIRE(h);
        CHECK(h->live);
        CHECK(!h->ready);
        CHECK(h->state == "starting");
    }
    SECTION("info") {
        response r;
        r.id = "\"i\"";
        r.op = op_kind::info;
        server_info info;
        info.version = "1.0.0";
        info.device = "opencl";
        info.devices = {{"cpu \"one\"", "opencl:cpu \"one\"", 8, 4}, {"two", "opencl:two", 1, 1}};
        info.limits = {{"max_vertices", 16777216}, {"max_lights", 4096}, {"big", std::uint64_t{1} << 63}};
        r.body = info;
        const std::string line = encode_json_response(r);
        const nlohmann::json j = nlohmann::json::parse(line);
        CHECK(j["protocol"] == protocol_version);
        const response d = decode_json_response(line);
        CHECK(d.op == op_kind::info);
        CHECK(d.id == "\"i\"");
        const auto* got = std::get_if<server_info>(&d.body);
        REQUIRE(got);
        CHECK(got->version == "1.0.0");
        CHECK(got->device == "opencl");
        REQUIRE(got->devices.size() == 2);
        CHECK(got->devices[0].name == "cpu \"one\"");
        CHECK(got->devices[0].path == "opencl:cpu \"one\"");
        CHECK(got->devices[0].compute_units == 8);
        CHECK(got->devices[0].vector_width == 4);
        CHECK(got->devices[1].name == "two");
        // The limits come back as a set (JSON objects have no order).
        auto limits = got->limits;
        std::sort(limits.begin(), limits.end());
        auto expected = info.limits;
        std::sort(expected.begin(), expected.end());
        CHECK(limits == expected);
    }
    SECTION("stats") {
        response r;
        r.id = "3";
        r.op = op_kind::stats;
        r.body = stats_snapshot{{{"jobs", 12.0}, {"queue_seconds", 0.125}, {"vertices", 1e12}}};
        const std::string line = encode_json_response(r);
        const response d = decode_json_response(line);
        CHECK(d.op == op_kind::stats);
        const auto* got = std::get_if<stats_snapshot>(&d.body);
        REQUIRE(got);
        auto values = got->values;
        std::sort(values.begin(), values.end());
        CHECK(values == std::vector<std::pair<std::string, double>>{
                            {"jobs", 12.0}, {"queue_seconds", 0.125}, {"vertices", 1e12}});
    }
    SECTION("empty stats") {
        response r;
        r.op = op_kind::stats;
        r.body = stats_snapshot{};
        const response d = decode_json_response(encode_json_response(r));
        CHECK(d.op == op_kind::stats);
        REQUIRE(std::get_if<stats_snapshot>(&d.body));
    }
}

TEST_CASE("stats counters are written as integers, a gauge's fraction as it is", "[protocol]") {
    response r;
    r.id = "4";
    r.op = op_kind::stats;
    r.body = stats_snapshot{{{"jobs", 4.0}, {"vertices", 1e12}, {"ready", 0.0}, {"mean_batch_size", 2.5}}};
    const std::string line = encode_json_response(r);
    CHECK(line.find("\"jobs\":4,") != std::string::npos);
    CHECK(line.find("4.0") == std::string::npos);
    const nlohmann::json counters = nlohmann::json::parse(line).at("counters");
    CHECK(counters.at("jobs").is_number_integer());
    CHECK(counters.at("vertices").is_number_integer());
    CHECK(counters.at("vertices").get<std::int64_t>() == 1000000000000);
    CHECK(counters.at("ready").is_number_integer());
    CHECK(counters.at("mean_batch_size").is_number_float());
    CHECK(counters.at("mean_batch_size").get<double>() == 2.5);
}

namespace {

// The line fed to a skimmer in pieces of `piece` bytes (0: random sizes, seeded).
response skim(std::string_view line, std::size_t piece, std::uint32_t seed = 1) {
    response_skimmer s;
    std::mt19937 rng(seed);
    for (std::size_t at = 0; at < line.size();) {
        const std::size_t n = piece ? piece : std::uniform_int_distribution<std::size_t>(1, 200)(rng);
        s.feed(line.substr(at, n));
        at += n;
    }
    return s.finish();
}

}  // namespace

TEST_CASE("response_skimmer reads an answer fed in pieces as decode_json_response does, but for its colors",
          "[protocol]") {
    scene two_sided = busy_scene();
    scene bytes = busy_scene();
    bytes.output.format = color_format::unorm8;
    response error_answer =
        response::failure("\"e\"", op_kind::light, error(error_code::too_large, "mesh.positions", "over [the] limit"));
    response health;
    health.op = op_kind::health;
    health.body = health_status{true, true, "ready"};
    response stats;
    stats.op = op_kind::stats;
    stats.body = stats_snapshot{{{"jobs", 3.0}, {"mean_batch_size", 1.5}}};
    response answers[5];
    answers[0] = light_response(two_sided, 3000);
    answers[1] = light_response(bytes, 700);
    answers[2] = std::move(error_answer);
    answers[3] = std::move(health);
    answers[4] = std::move(stats);
    for (const response& r : answers) {
        std::string line = encode_json_response(r);
        line.pop_back();  // '\n'
        const response full = decode_json_response(line);
        for (std::size_t piece : {std::size_t{0}, std::size_t{1}, std::size_t{7}, line.size()}) {
            INFO("op " << to_string(r.op) << ", ok " << r.ok << ", pieces of " << piece);
            const response d = skim(line, piece);
            CHECK(d.id == full.id);
            CHECK(d.ok == full.ok);
            CHECK(d.op == full.op);
            CHECK(d.code == full.code);
            CHECK(d.field == full.field);
            CHECK(d.message == full.message);
            CHECK(d.vertices == full.vertices);
            CHECK(d.stats.queue_us == full.stats.queue_us);
            CHECK(d.stats.compute_us == full.stats.compute_us);
            CHECK(d.stats.batch_size == full.stats.batch_size);
            CHECK(d.stats.device == full.stats.device);
            CHECK(d.body.index() == full.body.index());
            if (full.colors) {
                REQUIRE(d.colors);
                CHECK(d.colors->vertex_count == 0);
                CHECK(d.colors->front.empty());
            }
        }
    }
    SECTION("the colors are not kept") {
        std::string line = encode_json_response(light_response(two_sided, 3000));
        response_skimmer s;
        s.feed(line.substr(0, line.size() - 1));
        CHECK(s.kept() < 400);
        CHECK(line.size() > 100000);
        CHECK(s.finish().ok);
    }
    SECTION("a line that is not JSON is a parse error, and the next one reads as itself") {
        response_skimmer s;
        s.feed("{\"id\":1,\"ok\":tru");
        const auto e = error_of([&] { s.finish(); });
        REQUIRE(e);
        CHECK(e->code() == error_code::parse_error);
        s.feed("{\"id\":2,\"ok\":true,\"live\":true,\"ready\":false,\"state\":\"draining\"}");
        const response d = s.finish();
        CHECK(d.id == "2");
        CHECK(d.op == op_kind::health);
        CHECK(std::get<health_status>(d.body).state == "draining");
    }
}

// ---- binary frames -------------------------------------------------------------

TEST_CASE("a binary request round-trips bit-exactly", "[protocol]") {
    SECTION("with colors") {
        const job j = make_job(busy_scene(), 41);
        const binary_message m = encode_binary_request("\"b-7\"", j);
        const parsed_frame f = parse_head(m.head);
        REQUIRE(f.header.section_count == 3);
        CHECK(f.sections[0].kind == binary::section_kind::positions);
        CHECK(f.sections[0].bytes == 41 * 12);
        CHECK(f.sections[1].kind == binary::section_kind::normals);
        CHECK(f.sections[1].bytes == 41 * 12);
        CHECK(f.sections[2].kind == binary::section_kind::colors);
        CHECK(f.sections[2].bytes == 41 * 16);
        for (const auto& s : f.sections) CHECK(s.format == binary::section_format::float32);
        CHECK(m.size() == m.head.size() + 41 * 40);
        CHECK(f.envelope.find("\"mesh\"") == std::string::npos);
        CHECK(peek_id(f.envelope) == "\"b-7\"");
        const binary_layout layout = check_binary_request(f.sections, {});
        CHECK(layout.vertices == 41);
        CHECK(layout.colors);
        const request r = receive_binary(m);
        CHECK(r.id == "\"b-7\"");
        REQUIRE(r.job);
        check_same_scene(j.scene, r.job->scene);
        check_same_mesh(j.mesh, r.job->mesh);
    }
    SECTION("without colors") {
        scene s;
        s.lights = {light::gl_default(0)};
        const job j = make_job(s, 16);
        const binary_message m = encode_binary_request("99", j);
        const parsed_frame f = parse_head(m.head);
        CHECK(f.header.section_count == 2);
        CHECK(!check_binary_request(f.sections, {}).colors);
        const request r = receive_binary(m);
        CHECK(r.id == "99");
        REQUIRE(r.job);
        check_same_scene(j.scene, r.job->scene);
        check_same_mesh(j.mesh, r.job->mesh);
    }
    SECTION("no vertices") {
        const job j = make_job(scene{}, 0);
        const request r = receive_binary(encode_binary_request("1", j));
        REQUIRE(r.job);
        CHECK(r.job->mesh.vertex_count == 0);
    }
    SECTION("the encoded head starts with the header's fields") {
        const binary_message m = encode_binary_request("1", make_job(scene{}, 2));
        CHECK(m.head.substr(0, 4) == "FFLB");
        CHECK(m.head[4] == 1);
        CHECK(m.head[5] == 0);
        CHECK(m.head[6] == 2);
        CHECK(binary::starts_frame(static_cast<unsigned char>(m.head[0])));
        CHECK(!binary::starts_frame('{'));
    }
}

TEST_CASE("binary responses carry float32 or unorm8 sections of the right sizes", "[protocol]") {
    SECTION("float32, all four outputs") {
        scene s;
        s.light_model.two_side = true;
        s.light_model.color_control = color_control::separate_specular_color;
        const response r = light_response(s, 5);
        const binary_message m = encode_binary_response(r);
        const parsed_frame f = parse_head(m.head);
        REQUIRE(f.sections.size() == 4);
        const binary::section_kind kinds[] = {binary::section_kind::front, binary::section_kind::back,
                                              binary::section_kind::front_secondary,
                                              binary::section_kind::back_secondary};
        for (std::size_t k = 0; k < 4; ++k) {
            CHECK(f.sections[k].kind == kinds[k]);
            CHECK(f.sections[k].format == binary::section_format::float32);
            CHECK(f.sections[k].bytes == 5 * 16);
            REQUIRE(m.sections[k].size() == 5 * 16);
        }
        CHECK(std::memcmp(m.sections[1].data(), r.colors->back.data(), 80) == 0);
        CHECK(m.size() == m.head.size() + 4 * 80);
        CHECK(f.envelope.find("\"front\"") == std::string::npos);

        // Read back as a client would.
        lit_colors c = lit_colors::allocate(s, 5);
        host_buffer* outs[] = {&c.front, &c.back, &c.front_secondary, &c.back_secondary};
        for (std::size_t k = 0; k < 4; ++k) std::memcpy(outs[k]->data(), m.sections[k].data(), 80);
        const response d = decode_binary_response(f.envelope, std::move(c));
        CHECK(d.ok);
        CHECK(d.id == r.id);
        CHECK(d.vertices == 5);
        CHECK(d.stats.device == "opencl:some device");
        REQUIRE(d.colors);
        check_same_colors(*r.colors, *d.colors);
    }
    SECTION("unorm8, front only") {
        scene s;
        s.output.format = color_format::unorm8;
        const response r = light_response(s, 7);
        const binary_message m = encode_binary_response(r);
        const parsed_frame f = parse_head(m.head);
        REQUIRE(f.sections.size() == 1);
        CHECK(f.sections[0].kind == binary::section_kind::front);
        CHECK(f.sections[0].format == binary::section_format::unorm8);
        CHECK(f.sections[0].bytes == 7 * 4);
        CHECK(m.sections[0].size() == 7 * 4);
        CHECK(std::memcmp(m.sections[0].data(), r.colors->front.data(), 28) == 0);
        CHECK(nlohmann::json::parse(f.envelope)["format"] == "unorm8");
    }
    SECTION("an error has no sections") {
        const response r =
            response::failure("4", op_kind::light, error(error_code::too_large, "mesh.positions", "too many"));
        const binary_message m = encode_binary_response(r);
        const parsed_frame f = parse_head(m.head);
        CHECK(f.sections.empty());
        CHECK(m.sections.empty());
        const response d = decode_binary_response(f.envelope, lit_colors{});
        CHECK(!d.ok);
        CHECK(d.code == error_code::too_large);
        CHECK(d.field == "mesh.positions");
        CHECK(d.id == "4");
    }
}

TEST_CASE("malformed binary headers are parse errors", "[protocol]") {
    CHECK_NOTHROW(parse(header_bytes("FFLB", 1, 0, 0, 0)));
    CHECK(parse(header_bytes("FFLB", 1, 8, 1234, 0)).section_count == 8);
    CHECK(parse(header_bytes("FFLB", 1, 8, 1234, 0)).envelope_bytes == 1234);
    CHECK_ERROR(parse(header_bytes("FFLX", 1, 2, 10, 0)), error_code::parse_error, "", "magic");
    CHECK_ERROR(parse(header_bytes("{\"id", 1, 2, 10, 0)), error_code::parse_error, "", "magic");
    CHECK_ERROR(parse(header_bytes("FFLB", 2, 2, 10, 0)), error_code::parse_error, "", "version 2");
    CHECK_ERROR(parse(header_bytes("FFLB", 0, 2, 10, 0)), error_code::parse_error, "", "version 0");
    CHECK_ERROR(parse(header_bytes("FFLB", 256, 2, 10, 0)), error_code::parse_error, "", "version 256");
    CHECK_ERROR(parse(header_bytes("FFLB", 1, 9, 10, 0)), error_code::parse_error, "", "declares 9");
    CHECK_ERROR(parse(header_bytes("FFLB", 1, 0xffff, 10, 0)), error_code::parse_error, "", "at most 8");
    CHECK_ERROR(parse(header_bytes("FFLB", 1, 2, 10, 1)), error_code::parse_error, "", "flags");
    CHECK_ERROR(parse(header_bytes("FFLB", 1, 2, 10, 0x80000000u)), error_code::parse_error, "", "flags");
}

TEST_CASE("check_binary_request refuses bad section tables with their fields", "[protocol]") {
    using k = binary::section_kind;
    using sections = std::vector<binary::section>;
    const decode_limits limits{};
    CHECK(check_binary_request({sec(k::positions, 36), sec(k::normals, 36)}, limits).vertices == 3);
    CHECK(check_binary_request({sec(k::normals, 36), sec(k::colors, 48), sec(k::positions, 36)}, limits).colors);

    CHECK_ERROR(check_binary_request({sec(k::normals, 36)}, limits), error_code::invalid_argument, "mesh.positions",
                "required");
    CHECK_ERROR(check_binary_request({sec(k::positions, 36)}, limits), error_code::invalid_argument, "mesh.normals",
                "required");
    CHECK_ERROR(check_binary_request(sections{}, limits), error_code::invalid_argument, "mesh.positions", "required");
    CHECK_ERROR(check_binary_request({sec(k::positions, 13), sec(k::normals, 13)}, limits),
                error_code::invalid_argument, "mesh.positions", "13 bytes is not 12 per vertex");
    CHECK_ERROR(check_binary_request({sec(k::positions, 36), sec(k::normals, 24)}, limits),
                error_code::invalid_argument, "mesh.normals", "24 bytes, but positions has 36");
    CHECK_ERROR(check_binary_request({sec(k::positions, 36), sec(k::normals, 36), sec(k::colors, 32)}, limits),
                error_code::invalid_argument, "mesh.colors", "32 bytes for 3 vertices: expected 48");
    CHECK_ERROR(check_binary_request({sec(k::positions, 36), sec(k::normals, 36), sec(static_cast<k>(4), 8)}, limits),
                error_code::invalid_argument, "sections", "section kind 4");
    CHECK_ERROR(check_binary_request({sec(static_cast<k>(0), 0), sec(k::positions, 36), sec(k::normals, 36)}, limits),
                error_code::invalid_argument, "sections", "section kind 0");
    CHECK_ERROR(check_binary_request({sec(k::positions, 36), sec(k::normals, 36), sec(k::front, 48)}, limits),
                error_code::invalid_argument, "sections", "section kind 16");
    CHECK_ERROR(
        check_binary_request({sec(k::positions, 12, binary::section_format::unorm8), sec(k::normals, 12)}, limits),
        error_code::invalid_argument, "mesh.positions", "float32");
    CHECK_ERROR(
        check_binary_request(
            {sec(k::positions, 12), sec(k::normals, 12), sec(k::colors, 4, binary::section_format::unorm8)}, limits),
        error_code::invalid_argument, "mesh.colors", "float32");
    CHECK_ERROR(check_binary_request({sec(k::positions, 12), sec(k::normals, 12),
                                      sec(k::normals, 12, static_cast<binary::section_format>(7))},
                                     limits),
                error_code::invalid_argument, "mesh.normals", "");
    CHECK_ERROR(check_binary_request({sec(k::positions, 12), sec(k::normals, 12), sec(k::positions, 12)}, limits),
                error_code::invalid_argument, "mesh.positions", "given twice");
}

TEST_CASE("binary requests over the limits are too_large", "[protocol]") {
    using k = binary::section_kind;
    decode_limits limits;
    limits.max_vertices = 2;
    limits.max_lights = 1;
    CHECK(check_binary_request({sec(k::positions, 24), sec(k::normals, 24)}, limits).vertices == 2);
    CHECK_ERROR(check_binary_request({sec(k::positions, 36), sec(k::normals, 36)}, limits), error_code::too_large,
                "mesh.positions", "3 vertices is over the limit of 2");
    // Declared sizes far past memory, refused before anything is allocated.
    const std::uint64_t huge = std::uint64_t{12} << 60;
    CHECK_ERROR(check_binary_request({sec(k::positions, huge), sec(k::normals, huge)}, limits), error_code::too_large,
                "mesh.positions", "over the limit");
    CHECK_ERROR(check_binary_request({sec(k::positions, huge), sec(k::normals, 24)}, decode_limits{}),
                error_code::too_large, "mesh.positions", "over the limit");

    scene s;
    s.lights = {light::gl_default(0), light::gl_default(1)};
    CHECK_ERROR(receive_binary(encode_binary_request("1", make_job(s, 2)), limits), error_code::too_large, "lights",
                "2 lights is over the limit of 1");
}

TEST_CASE("binary envelopes are held to the same rules", "[protocol]") {
    std::string id = "null";
    SECTION("the mesh does not travel in the envelope") {
        CHECK_ERROR(
            decode_binary_request(R"({"id":1,"mesh":{"positions":[],"normals":[]}})", mesh::allocate(0, false), {}, id),
            error_code::invalid_argument, "mesh", "sections");
        CHECK(id == "1");
    }
    SECTION("validation applies") {
        CHECK_ERROR(
            decode_binary_request(R"({"id":2,"lights":[{"spot_cutoff":95}]})", mesh::allocate(1, false), {}, id),
            error_code::invalid_argument, "lights[0].spot_cutoff", "95");
        job j = make_job(scene{}, 3);
        j.mesh.normal_data()[7] = std::numeric_limits<float>::quiet_NaN();
        CHECK_ERROR(receive_binary(encode_binary_request("3", j)), error_code::invalid_argument, "mesh.normals[7]",
                    "NaN");
    }
    SECTION("a non-finite value anywhere in a big section is found and named") {
        // Validation checks 4 values at a time and then the rest one by one: every place
        // (first and last of a block, the tail) and every kind (NaN, either infinity).
        const std::size_t n = 1001;  // 3003 floats: 750 blocks of 4, and 3 more
        const float bad[] = {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                             -std::numeric_limits<float>::infinity()};
        const char* names[] = {"NaN", "infinity", "-infinity"};
        for (const std::size_t at : {std::size_t{0}, std::size_t{3}, std::size_t{4}, std::size_t{1601},
                                     std::size_t{2999}, std::size_t{3000}, std::size_t{3002}}) {
            for (int k = 0; k < 3; ++k) {
                job j = make_job(scene{}, n);
                j.mesh.position_data()[at] = bad[k];
                CHECK_ERROR(receive_binary(encode_binary_request("4", j)), error_code::invalid_argument,
                            "mesh.positions[" + std::to_string(at) + "]", names[k]);
            }
        }
        // The largest finite values, either sign, pass.
        job j = make_job(scene{}, n);
        j.mesh.normal_data()[100] = std::numeric_limits<float>::max();
        j.mesh.normal_data()[3002] = -std::numeric_limits<float>::max();
        CHECK_NOTHROW(receive_binary(encode_binary_request("5", j)));
    }
    SECTION("colors need color material") {
        CHECK_ERROR(decode_binary_request(R"({"id":3})", mesh::allocate(1, true), {}, id), error_code::invalid_argument,
                    "mesh.colors", "without color_material");
        CHECK_ERROR(decode_binary_request(R"({"id":3,"color_material":{}})", mesh::allocate(1, false), {}, id),
                    error_code::invalid_argument, "mesh.colors", "required");
    }
    SECTION("an envelope that is not JSON") {
        CHECK_ERROR(decode_binary_request(R"({"id":4,)", mesh::allocate(1, false), {}, id), error_code::parse_error, "",
                    "invalid JSON");
    }
    SECTION("peek_id") {
        CHECK(peek_id(R"({"op":"bogus","id":"x"})") == "\"x\"");
        CHECK(peek_id(R"({"id":12.5,"lights":7})") == "12.5");
        CHECK(peek_id(R"({"id":"x",)") == "null");
        CHECK(peek_id(R"([{"id":1}])") == "null");
        CHECK(peek_id(R"({"op":"health"})") == "null");
        CHECK(peek_id(R"({"id":[1]})") == "null");
    }
}

// ---- scene files ------------------------------------------------------------

TEST_CASE("decode_scene reads a job without its mesh", "[protocol]") {
    SECTION("a scene round-trips through a request without its mesh") {
        const scene s = busy_scene();
        std::string text = encode_json_request("1", make_job(s, 0));
        const auto mesh_at = text.find(",\"mesh\":");
        REQUIRE(mesh_at != std::string::npos);
        text = text.substr(0, mesh_at) + "}";
        check_same_scene(s, decode_scene(text));
    }
    SECTION("id and op light are allowed") {
        const scene s = decode_scene(R"({"id":"scene-1","op":"light","lights":[{},{"diffuse":[1,0,0,1]}]})");
        REQUIRE(s.lights.size() == 2);
        CHECK(s.lights[0].diffuse == glm::vec4(1.0f));
        CHECK(s.lights[1].diffuse == glm::vec4(1, 0, 0, 1));
        CHECK(decode_scene("{}").lights.empty());
    }
    SECTION("the mesh is refused with a clear message") {
        CHECK_ERROR(decode_scene(R"({"mesh":{"positions":[],"normals":[]}})"), error_code::invalid_argument, "mesh",
                    "a scene file has no mesh");
    }
    SECTION("other ops are refused") {
        CHECK_ERROR(decode_scene(R"({"op":"health"})"), error_code::invalid_argument, "op", "\"light\"");
        CHECK_ERROR(decode_scene(R"({"op":3})"), error_code::invalid_argument, "op", "expected a string");
    }
    SECTION("the scene's rules apply") {
        CHECK_ERROR(decode_scene(R"({"lights":[{},{"spot_cutoff":95}]})"), error_code::invalid_argument,
                    "lights[1].spot_cutoff", "95 is outside [0,90] and is not 180");
        CHECK_ERROR(decode_scene(R"({"light_model":{"twoside":true}})"), error_code::invalid_argument,
                    "light_model.twoside", "unknown field");
        CHECK_ERROR(decode_scene(R"({"colour_material":{}})"), error_code::invalid_argument, "colour_material",
                    "unknown field");
        CHECK_ERROR(decode_scene(R"({"modelview":[0,0,0,0, 0,0,0,0, 0,0,0,0, 0,0,0,1]})"), error_code::invalid_argument,
                    "modelview", "not invertible");
        CHECK_ERROR(decode_scene(R"({"output":{"format":"unorm8","clamp":false}})"), error_code::invalid_argument,
                    "output.format", "clamp");
    }
    SECTION("what is not a JSON object") {
        CHECK_ERROR(decode_scene("[]"), error_code::invalid_argument, "", "JSON object");
        CHECK_ERROR(decode_scene("{"), error_code::parse_error, "", "invalid JSON");
    }
}

TEST_CASE("a required token is checked before the job is read", "[protocol][security]") {
    decode_limits limits;
    limits.token = std::make_shared<const access_token>("0123456789abcdef-token");
    std::string id;
    // Wrong or missing: unauthorized even when the rest of the request is invalid,
    // so nothing of it is read for a stranger.
    for (const char* text : {R"({"id":1,"lights":[{"spot_cutoff":95}],"mesh":{"positions":[],"normals":[]}})",
                             R"({"id":1,"token":"0123456789abcdef-tokeN","mesh":{"positions":[],"normals":[]}})",
                             R"({"id":1,"token":"0123456789abcdef-token-","op":"info"})"}) {
        INFO(text);
        try {
            (void)decode_json_request(text, false, limits, id);
            FAIL("accepted");
        } catch (const error& e) {
            CHECK(e.code() == error_code::unauthorized);
            CHECK(e.field() == "token");
        }
        CHECK(id == "1");
    }
    // Right: decoded as usual; health needs none.
    const request ok = decode_json_request(
        R"({"id":2,"token":"0123456789abcdef-token","mesh":{"positions":[0,0,0],"normals":[0,0,1]}})", false, limits,
        id);
    REQUIRE(ok.job);
    CHECK(ok.job->mesh.vertex_count == 1);
    CHECK(decode_json_request(R"({"id":3,"op":"health"})", false, limits, id).op == op_kind::health);
    // A binary envelope is checked on its own, before its sections are received.
    CHECK_THROWS_AS(check_token(R"({"id":4,"op":"light"})", limits), error);
    CHECK_NOTHROW(check_token(R"({"id":4,"token":"0123456789abcdef-token"})", limits));
    CHECK_NOTHROW(check_token(R"({"id":4})", decode_limits{}));
    // Without a required token, a token is accepted and ignored.
    CHECK(decode_json_request(R"({"id":5,"token":"whatever","op":"info"})", false, decode_limits{}, id).op ==
          op_kind::info);
}

TEST_CASE("access_token compares whole tokens and refuses bad ones", "[security]") {
    const access_token t("abcdefghijklmnop");
    CHECK(t.required());
    CHECK(t.matches("abcdefghijklmnop"));
    CHECK_FALSE(t.matches("abcdefghijklmnoq"));
    CHECK_FALSE(t.matches("abcdefghijklmno"));
    CHECK_FALSE(t.matches("abcdefghijklmnopq"));
    CHECK_FALSE(t.matches(""));
    CHECK_FALSE(t.matches(std::string_view("abcdefghijklmnop\0", 17)));
    CHECK(access_token().matches("anything"));
    CHECK_FALSE(access_token().required());
    CHECK_THROWS_AS(access_token("too short"), std::invalid_argument);
    CHECK_THROWS_AS(access_token(std::string(1025, 'x')), std::invalid_argument);
    CHECK_THROWS_AS(access_token("sixteen chars \tx"), std::invalid_argument);
    // encoders carry it, escaped as JSON
    job j;
    j.scene.lights.resize(1);
    j.mesh = mesh::allocate(1, false);
    const std::string line = encode_json_request("1", j, "abcdefghijklmnop");
    CHECK(line.find("\"token\":\"abcdefghijklmnop\"") != std::string::npos);
    CHECK(encode_json_request("1", j).find("token") == std::string::npos);
}
