// record_compare, the tests' whole-record comparison: a difference planted in
// every field of every record type is found and named (the fields walked with
// PFR as the comparison walks them, so a field added later is planted in too),
// identical records compare equal, floats compare by their bits, and only
// lit_colors' unwritten padding goes uncompared.
#include <bit>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <boost/pfr.hpp>

#include "fflight/protocol.hpp"
#include "record_compare.hpp"
#include "test_codec_support.hpp"

namespace fflight {
namespace {

using codec_test::busy_scene;
using codec_test::light_response;
using codec_test::make_job;

template <class T>
constexpr bool is_optional_v = record_compare::detail::is_optional<T>::value;
template <class T>
constexpr bool is_unique_ptr_v = record_compare::detail::is_unique_ptr<T>::value;
template <class T>
constexpr bool is_glm_v = record_compare::detail::is_glm_vec<T>::value || record_compare::detail::is_glm_mat<T>::value;

// Changes each leaf of a record in place, one at a time (a float's sign and
// its lowest bit, a flag, an enum, a count, a buffer's bytes and size, an
// element more, an optional emptied), calls check(path) with the leaf changed,
// `path` naming it as record_compare does, and restores it.
class planter {
  public:
    explicit planter(std::function<void(const std::string&)> check) : check_(std::move(check)) {}

    std::size_t planted() const { return planted_; }

    template <class T>
    void visit(T& x, const std::string& path) {
        if constexpr (std::is_floating_point_v<T>) {
            const T saved = x;
            using bits = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;
            for (const bits flip : {bits{1} << (8 * sizeof(T) - 1), bits{1}}) {
                x = std::bit_cast<T>(static_cast<bits>(std::bit_cast<bits>(saved) ^ flip));
                plant(path);
            }
            x = saved;
        } else if constexpr (std::is_same_v<T, bool>) {
            x = !x;
            plant(path);
            x = !x;
        } else if constexpr (std::is_enum_v<T>) {
            const T saved = x;
            x = static_cast<T>(static_cast<std::underlying_type_t<T>>(x) + 1);
            plant(path);
            x = saved;
        } else if constexpr (std::is_integral_v<T>) {
            ++x;
            plant(path);
            --x;
        } else if constexpr (record_compare::detail::is_chrono<T>::value) {
            const T saved = x;
            x += typename T::duration(1);
            plant(path);
            x = saved;
        } else if constexpr (std::is_same_v<T, std::string>) {
            x += "!";
            plant(path);
            x.pop_back();
        } else if constexpr (is_glm_v<T>) {
            for (typename T::length_type i = 0; i < T::length(); ++i) visit(x[i], path + "[" + std::to_string(i) + "]");
        } else if constexpr (std::is_same_v<T, host_buffer>) {
            visit_buffer(x, x.size(), path);
        } else if constexpr (is_optional_v<T> || is_unique_ptr_v<T>) {
            visit_holder(x, path);
        } else if constexpr (record_compare::detail::sequence<T>) {
            visit_vector(x, path);
        } else {
            visit_fields(x, path);
        }
    }

    template <class R>
    void visit_fields(R& record, const std::string& path) {
        boost::pfr::for_each_field(record, [&](auto& field, auto index) { visit_field(record, field, path, index); });
    }

    // Field `index` of `record`, a buffer as far as the comparison reads it.
    template <class R, class F, class Index>
    void visit_field(R& record, F& field, const std::string& path, Index) {
        const std::string name(record_compare::field_name<R, Index::value>());
        const std::string at = path.empty() ? name : path + "." + name;
        if constexpr (std::is_same_v<F, host_buffer>) {
            visit_buffer(field, record_compare::bytes_compared(record, field), at);
        } else {
            visit(field, at);
        }
    }

  private:
    void plant(const std::string& path) {
        ++planted_;
        check_(path);
    }

    // Its first and last compared bytes, and its size.
    void visit_buffer(host_buffer& b, std::size_t compared, const std::string& path) {
        for (const std::size_t at : {std::size_t{0}, compared - 1}) {
            if (compared == 0) break;
            b.data()[at] ^= std::byte{1};
            plant(path);
            b.data()[at] ^= std::byte{1};
        }
        host_buffer other = host_buffer::zeroed(b.size() + 16);
        std::swap(b, other);
        plant(path);
        std::swap(b, other);
    }

    template <class H>
    void visit_holder(H& x, const std::string& path) {
        if (!x) {
            if constexpr (is_optional_v<H>) {
                x.emplace();
            } else {
                x = std::make_unique<typename H::element_type>();
            }
            plant(path);
            x.reset();
            return;
        }
        visit(*x, path);
        H saved = std::move(x);
        x.reset();
        plant(path);
        x = std::move(saved);
    }

    template <class V>
    void visit_vector(V& v, const std::string& path) {
        for (std::size_t i = 0; i < v.size(); ++i) visit(v[i], path + "[" + std::to_string(i) + "]");
        v.push_back(v.empty() ? typename V::value_type{} : v.back());
        plant(path);
        v.pop_back();
    }

    std::function<void(const std::string&)> check_;
    std::size_t planted_ = 0;
};

// Two records made alike compare equal; each difference planted in the
// second is the first one found, at the path it was planted at; every field
// of T takes at least one.
template <class T, class Make>
void plant_in_every_field(Make make) {
    const T a = make();
    T b = make();
    REQUIRE(record_compare::difference(a, b).empty());
    planter p([&](const std::string& path) {
        const std::string found = record_compare::difference(a, b);
        INFO("planted at " << path << ", found at " << found);
        CHECK(found.rfind(path + ": ", 0) == 0);
    });
    boost::pfr::for_each_field(b, [&](auto& field, auto index) {
        const std::size_t before = p.planted();
        p.visit_field(b, field, "", index);
        constexpr std::size_t i = decltype(index)::value;
        const std::string_view name = record_compare::field_name<T, i>();
        INFO("field " << name);
        CHECK(p.planted() > before);
    });
    CHECK(record_compare::difference(a, b).empty());
}

request busy_request() {
    request r;
    r.id = "\"r-7\"";
    r.job = std::make_unique<job>(make_job(busy_scene(), 3));
    return r;
}

lit_colors busy_colors(color_format f) {
    scene s = busy_scene();  // two-sided with separate specular: every output
    s.output.format = f;
    return std::move(*light_response(s, 5).colors);
}

}  // namespace

// Not in the anonymous namespace: Clang refuses record_compare's undefined
// object of a type without linkage.
struct record_compare_probe {
    int first;
    glm::vec3 second_one;
    std::vector<float> x2;
};
using probe = record_compare_probe;

TEST_CASE("record_compare finds a difference planted in any field of any record", "[records]") {
    plant_in_every_field<material>([] { return busy_scene().front; });
    plant_in_every_field<light>([] { return busy_scene().lights[1]; });
    plant_in_every_field<light_model>([] { return busy_scene().light_model; });
    plant_in_every_field<color_material>([] { return *busy_scene().color_material; });
    plant_in_every_field<output_options>([] { return busy_scene().output; });
    plant_in_every_field<scene>([] { return busy_scene(); });
    plant_in_every_field<scene>([] { return scene{}; });  // no lights, no color material
    plant_in_every_field<mesh>([] { return make_job(busy_scene(), 21).mesh; });
    plant_in_every_field<mesh>([] { return make_job(scene{}, 0).mesh; });
    plant_in_every_field<job>([] { return make_job(busy_scene(), 3); });
    plant_in_every_field<lit_colors>([] { return busy_colors(color_format::float32); });
    plant_in_every_field<lit_colors>([] { return busy_colors(color_format::unorm8); });
    plant_in_every_field<request>(busy_request);
    plant_in_every_field<request>([] { return request{}; });  // no job
}

TEST_CASE("record_compare names the first difference, and the values' bits", "[records]") {
    scene a = busy_scene(), b = busy_scene();
    a.lights[2].spot_direction[1] = 1.0f;
    b.lights[2].spot_direction[1] = -0.0f;
    CHECK(record_compare::difference(a, b) == "lights[2].spot_direction[1]: 1 (0x3f800000) vs -0 (0x80000000)");
    b.normalize = !a.normalize;  // a field before the lights
    CHECK(record_compare::difference(a, b) == "normalize: true vs false");
    b = busy_scene();
    b.color_material.reset();
    CHECK(record_compare::difference(a, b) == "lights[2].spot_direction[1]: 1 (0x3f800000) vs -0 (0x80000000)");
    a.lights[2].spot_direction[1] = -0.0f;
    CHECK(record_compare::difference(a, b) == "color_material: present vs absent");
    b.lights.pop_back();
    CHECK(record_compare::difference(a, b) == "lights: 3 vs 2 elements");
    CHECK(record_compare::difference(a.output.format, color_format::float32, "format") == "format: enum 1 vs 0");
}

TEST_CASE("record_compare compares floats by their bits", "[records]") {
    CHECK(!record_compare::difference(0.0f, -0.0f).empty());
    const float nan = std::bit_cast<float>(std::uint32_t{0x7fc00000});
    const float other_nan = std::bit_cast<float>(std::uint32_t{0x7fc00001});
    CHECK(record_compare::difference(nan, nan).empty());  // where == would say they differ
    CHECK(!record_compare::difference(nan, other_nan).empty());
    CHECK(!record_compare::difference(glm::vec4(0.0f), glm::vec4(0.0f, 0.0f, -0.0f, 0.0f)).empty());
    CHECK(!record_compare::difference(1.0, std::nextafter(1.0, 2.0)).empty());
}

TEST_CASE("record_compare reads mesh padding and ignores lit_colors' unwritten padding", "[records]") {
    const mesh a = make_job(busy_scene(), 5).mesh;
    mesh b = make_job(busy_scene(), 5).mesh;
    b.normals.data()[b.normals.size() - 1] = std::byte{0x80};  // past the last vertex
    CHECK(record_compare::difference(a, b) == "normals: 1 of " + std::to_string(b.normals.size()) +
                                                  " bytes differ, the first at byte " +
                                                  std::to_string(b.normals.size() - 1) + ": 0x00 vs 0x80");

    const lit_colors x = busy_colors(color_format::float32);
    lit_colors y = busy_colors(color_format::float32);
    const std::size_t used = y.vertex_count * lit_colors::bytes_per_vertex(y.format);
    REQUIRE(y.back.size() > used);
    y.back.data()[used] = ~x.back.data()[used];
    CHECK(record_compare::difference(x, y).empty());
    y.back.data()[used - 1] = ~x.back.data()[used - 1];
    CHECK(record_compare::difference(x, y).rfind("back: 1 of " + std::to_string(used) + " bytes differ", 0) == 0);
}

TEST_CASE("record_compare reads the fields' names", "[records]") {
    CHECK(record_compare::field_name<probe, 0>() == "first");
    CHECK(record_compare::field_name<probe, 1>() == "second_one");
    CHECK(record_compare::field_name<probe, 2>() == "x2");
    const probe a{1, {0.5f, 2.0f, 3.0f}, {1.0f, 2.0f}};
    probe b = a;
    b.x2[1] = 4.0f;
    CHECK(record_compare::difference(a, b, "p") == "p.x2[1]: 2 (0x40000000) vs 4 (0x40800000)");
}

}  // namespace fflight
