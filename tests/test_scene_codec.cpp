// Scene jobs on the wire (JOB-FORMAT.md, "Scenes"): JSON requests with
// `objects` round-trip object by object, their errors name the object, the
// limits count all objects together, and the answer's `objects` carry each
// object's colors.
#include <random>
#include <string>
#include <vector>

#include "fflight/frame_reader.hpp"
#include "fflight/random_scene.hpp"
#include "fflight/response_skimmer.hpp"
#include "fflight/validate.hpp"
#include "test_codec_support.hpp"

using namespace fflight;
using namespace fflight::codec_test;
using Catch::Matchers::Contains;
using fflight::test::engine;

namespace {

job random_scene_of(std::mt19937_64& rng, std::size_t objects) {
    random_scene_options o;
    std::vector<job> parts;
    for (std::size_t k = 0; k < objects; ++k) {
        o.vertices = rng() % 40;
        parts.push_back(random_job(rng, o));
    }
    std::vector<const job*> ptrs;
    for (const job& p : parts) ptrs.push_back(&p);
    return make_scene(parts.front().scene, ptrs);
}

request decode(const std::string& text, const decode_limits& limits = {}) {
    std::string id;
    return decode_json_request(text, false, limits, id);
}

// A scene request of objects given as JSON texts (their meshes one vertex each unless given).
std::string scene_text(const std::vector<std::string>& objects, const std::string& top = "") {
    std::string s = R"({"id":1,"op":"light")" + top + R"(,"objects":[)";
    for (std::size_t k = 0; k < objects.size(); ++k) s += (k ? "," : "") + objects[k];
    return s + "]}";
}

// What the server does with a binary scene: the table checked, the mesh
// allocated from its layout, the sections received where targets() says.
request receive_frame(const binary_message& m, const decode_limits& limits = {}) {
    const parsed_frame f = parse_head(m.head);
    const binary_layout layout = check_binary_request(f.sections, limits);
    binary_request_frame frame;
    frame.mesh =
        layout.parts.empty() ? mesh::allocate(layout.vertices, layout.colors) : mesh::allocate_parts(layout.parts);
    frame.sections = f.sections;
    const auto targets = frame.targets();
    REQUIRE(targets.size() == m.sections.size());
    for (std::size_t i = 0; i < targets.size(); ++i) {
        REQUIRE(targets[i].size() == m.sections[i].size());
        if (!targets[i].empty()) std::memcpy(targets[i].data(), m.sections[i].data(), targets[i].size());
    }
    std::string id;
    return decode_binary_request(f.envelope, std::move(frame.mesh), limits, id);
}

// Object by object, `a` and `b` are the same scene.
void check_same_objects(const job& a, const job& b) {
    REQUIRE(a.objects.size() == b.objects.size());
    for (std::size_t k = 0; k < a.objects.size(); ++k) {
        INFO("object " << k);
        const job x = object_job(a, k), y = object_job(b, k);
        check_same_scene(x.scene, y.scene);
        check_same_mesh(x.mesh, y.mesh);
        CHECK(a.objects[k].first == b.objects[k].first);
    }
}

const std::string one = R"({"mesh":{"positions":[0,0,0],"normals":[0,0,1]}})";

}  // namespace

TEST_CASE("a scene request round-trips object by object through JSON", "[protocol][scenes]") {
    std::mt19937_64 rng(20261219);
    for (std::size_t n : {std::size_t{1}, std::size_t{2}, std::size_t{17}}) {
        const job j = random_scene_of(rng, n);
        const request r = decode(encode_json_request("1", j));
        REQUIRE(r.job);
        REQUIRE(r.job->objects.size() == n);
        check_same_mesh(r.job->mesh, j.mesh);
        check_same_objects(*r.job, j);
        // The binary frame: each object's arrays as sections, the same job.
        const binary_message m = encode_binary_request("2", j);
        const parsed_frame f = parse_head(m.head);
        std::size_t expected_sections = 0;
        for (const scene_object& o : j.objects) expected_sections += 2 + o.has_colors;
        CHECK(f.sections.size() == expected_sections);
        CHECK(f.envelope.find("\"mesh\"") == std::string::npos);
        const request b = receive_frame(m);
        REQUIRE(b.job);
        check_same_objects(*b.job, *r.job);
        check_same_scene(b.job->scene, r.job->scene);
        check_same_mesh(b.job->mesh, r.job->mesh);  // the sections' parts not kept: the same mesh as JSON's
    }
}

TEST_CASE("a binary scene's section table: each object's from its positions on", "[protocol][scenes]") {
    using k = binary::section_kind;
    decode_limits limits;
    const binary_layout l =
        check_binary_request({sec(k::positions, 24), sec(k::normals, 24), sec(k::positions, 0), sec(k::normals, 0),
                              sec(k::positions, 12), sec(k::normals, 12), sec(k::colors, 16)},
                             limits);
    REQUIRE(l.parts.size() == 3);
    CHECK(l.vertices == 3);
    CHECK(l.colors);
    CHECK((l.parts[0].vertices == 2 && !l.parts[0].colors && l.parts[1].vertices == 0 && l.parts[2].colors));
    CHECK_ERROR(check_binary_request({sec(k::normals, 12), sec(k::positions, 12), sec(k::positions, 12)}, limits),
                error_code::invalid_argument, "sections", "in order");
    CHECK_ERROR(check_binary_request(
                    {sec(k::positions, 12), sec(k::normals, 12), sec(k::positions, 24), sec(k::normals, 12)}, limits),
                error_code::invalid_argument, "objects[1].mesh.normals", "");
    CHECK_ERROR(check_binary_request({sec(k::positions, 12), sec(k::normals, 12), sec(k::positions, 12),
                                      sec(k::normals, 12), sec(k::colors, 12)},
                                     limits),
                error_code::invalid_argument, "objects[1].mesh.colors", "");
    limits.max_vertices = 2;
    CHECK_ERROR(check_binary_request(
                    {sec(k::positions, 24), sec(k::normals, 24), sec(k::positions, 12), sec(k::normals, 12)}, limits),
                error_code::too_large, "objects", "all objects together");
    limits = {};
    limits.max_objects = 1;
    CHECK_ERROR(check_binary_request(
                    {sec(k::positions, 12), sec(k::normals, 12), sec(k::positions, 12), sec(k::normals, 12)}, limits),
                error_code::too_large, "objects", "limit of 1");
    // The envelope must list as many objects as the sections declare, without meshes.
    std::mt19937_64 rng(7);
    const job j = random_scene_of(rng, 3);
    const binary_message m = encode_binary_request("1", j);
    const parsed_frame f = parse_head(m.head);
    const std::vector<mesh::part> parts = check_binary_request(f.sections, {}).parts;
    std::string id;
    CHECK_ERROR(decode_binary_request(R"({"id":1,"objects":[{},{}]})", mesh::allocate_parts(parts), {}, id),
                error_code::invalid_argument, "objects", "sections declare 3");
    CHECK_ERROR(decode_binary_request(R"({"id":1})", mesh::allocate_parts(parts), {}, id), error_code::invalid_argument,
                "objects", "declare 3");
    CHECK_ERROR(decode_binary_request(R"({"id":1,"objects":[{},{"mesh":{}},{}]})", mesh::allocate_parts(parts), {}, id),
                error_code::invalid_argument, "objects[1].mesh", "sections");
}

TEST_CASE("a scene's errors name the object", "[protocol][scenes]") {
    const std::string bad_shininess = R"({"material":{"front":{"shininess":200}},)" + one.substr(1);
    CHECK_ERROR(decode(scene_text({one, one, bad_shininess})), error_code::invalid_argument,
                "objects[2].material.front.shininess", "outside [0,128]");
    CHECK_ERROR(decode(scene_text({one, R"({"mesh":{"positions":[0,0,0],"normals":[0,0]}})"})),
                error_code::invalid_argument, "objects[1].mesh.normals", "expected 3");
    CHECK_ERROR(decode(scene_text({one, R"({"mesh":{"positions":[0,0,0],"normals":[0,0,"x"]}})"})),
                error_code::invalid_argument, "objects[1].mesh.normals[2]", "");
    CHECK_ERROR(decode(scene_text({R"({"color_material":{},)" + one.substr(1)})), error_code::invalid_argument,
                "objects[0].mesh.colors", "required when color_material");
    CHECK_ERROR(decode(scene_text({one, R"({"modelview":[1,0,0,0,0,1,0,0,0,0,0,0,0,0,0,1],)" + one.substr(1)})),
                error_code::invalid_argument, "objects[1].modelview", "not invertible");
    CHECK_ERROR(decode(scene_text({one, R"({"normalize":true})"})), error_code::invalid_argument, "objects[1].mesh",
                "required in each object");
    CHECK_ERROR(decode(scene_text({one, R"({"lights":[],)" + one.substr(1)})), error_code::invalid_argument,
                "objects[1].lights", "top level");
    CHECK_ERROR(decode(scene_text({one, R"({"bogus":1,)" + one.substr(1)})), error_code::invalid_argument,
                "objects[1].bogus", "");
    CHECK_ERROR(decode(scene_text({one, "3"})), error_code::invalid_argument, "objects[1]", "");
    CHECK_ERROR(decode(scene_text({})), error_code::invalid_argument, "objects", "at least one");
    CHECK_ERROR(decode(scene_text({one}, R"(,"mesh":{"positions":[],"normals":[]})")), error_code::invalid_argument,
                "objects", "never both");
    CHECK_ERROR(decode(scene_text({one}, R"(,"normalize":true)")), error_code::invalid_argument, "normalize",
                "in the objects");
    CHECK_ERROR(decode(scene_text({one}, R"(,"lights":[{"spot_cutoff":95}])")), error_code::invalid_argument,
                "lights[0].spot_cutoff", "outside");
}

TEST_CASE("a scene's limits: vertices over all objects, and the number of objects", "[protocol][scenes]") {
    decode_limits limits;
    limits.max_vertices = 5;
    const std::string three = R"({"mesh":{"positions":[0,0,0,1,1,1,2,2,2],"normals":[0,0,1,0,0,1,0,0,1]}})";
    CHECK(decode(scene_text({three, one, one}), limits).job->object_vertices() == 5);
    CHECK_ERROR(decode(scene_text({three, three}), limits), error_code::too_large, "objects", "over all objects");
    limits = {};
    limits.max_objects = 2;
    CHECK(decode(scene_text({one, one}), limits).job->objects.size() == 2);
    CHECK_ERROR(decode(scene_text({one, one, one}), limits), error_code::too_large, "objects", "limit of 2");
    CHECK(decode_limits{}.max_objects >= 1000);
}

TEST_CASE("a scene's answer carries each object's colors in objects", "[protocol][scenes]") {
    std::mt19937_64 rng(20261220);
    for (int round = 0; round < 6; ++round) {
        const job j = random_scene_of(rng, 1 + rng() % 6);
        response r;
        r.id = "5";
        r.vertices = j.object_vertices();
        lit_colors c = lit_colors::allocate(j.scene, j.mesh.vertex_count);
        reference_light(j, c);
        for (const scene_object& o : j.objects) r.objects.push_back({o.first, o.vertex_count});
        r.colors = std::move(c);
        const std::string line = encode_json_response(r);
        CHECK_THAT(line, Contains("\"objects\":[{\"front\":["));
        const json_text pooled = encode_json_response_pooled(r);
        CHECK(std::string(reinterpret_cast<const char*>(pooled.bytes().data()), pooled.length) == line);
        const response back = decode_json_response(line.substr(0, line.size() - 1));
        REQUIRE(back.objects.size() == j.objects.size());
        CHECK(back.vertices == j.object_vertices());
        const std::size_t bpv = lit_colors::bytes_per_vertex(r.colors->format);
        for (std::size_t k = 0; k < j.objects.size(); ++k) {
            const auto [first, count] = back.objects[k];
            CHECK(count == j.objects[k].vertex_count);
            const host_buffer* a[] = {&r.colors->front, &r.colors->back, &r.colors->front_secondary,
                                      &r.colors->back_secondary};
            const host_buffer* b[] = {&back.colors->front, &back.colors->back, &back.colors->front_secondary,
                                      &back.colors->back_secondary};
            for (int o = 0; o < 4; ++o) {
                REQUIRE(a[o]->empty() == b[o]->empty());
                if (a[o]->empty() || count == 0) continue;
                INFO("object " << k << ", output " << o);
                CHECK(std::memcmp(a[o]->data() + j.objects[k].first * bpv, b[o]->data() + first * bpv, count * bpv) ==
                      0);
            }
        }
    }
}

TEST_CASE("a binary scene answer: one section an output, the objects' colors back to back", "[protocol][scenes]") {
    std::mt19937_64 rng(20261221);
    for (int round = 0; round < 4; ++round) {
        const job j = random_scene_of(rng, 1 + rng() % 6);
        response r;
        r.id = "6";
        r.vertices = j.object_vertices();
        lit_colors c = lit_colors::allocate(j.scene, j.mesh.vertex_count);
        reference_light(j, c);
        for (const scene_object& o : j.objects) r.objects.push_back({o.first, o.vertex_count});
        r.colors = std::move(c);
        const binary_message m = encode_binary_response(r);
        const parsed_frame f = parse_head(m.head);
        // What the client receives: each section's bytes, contiguous.
        lit_colors got;
        got.format = r.colors->format;
        const std::size_t bpv = lit_colors::bytes_per_vertex(got.format);
        got.vertex_count = j.object_vertices();
        std::size_t span = 0;
        for (const binary::section& s : f.sections) {
            CHECK(s.bytes == got.vertex_count * bpv);
            host_buffer b = lit_colors::output_buffer(got.format, got.vertex_count);
            std::size_t at = 0;
            while (at < s.bytes) {
                REQUIRE(span < m.sections.size());
                std::memcpy(b.data() + at, m.sections[span].data(), m.sections[span].size());
                at += m.sections[span++].size();
            }
            CHECK(at == s.bytes);
            (s.kind == binary::section_kind::front             ? got.front
             : s.kind == binary::section_kind::back            ? got.back
             : s.kind == binary::section_kind::front_secondary ? got.front_secondary
                                                               : got.back_secondary) = std::move(b);
        }
        CHECK(span == m.sections.size());
        const response from_binary = decode_binary_response(f.envelope, std::move(got));
        const std::string line = encode_json_response(r);
        const response from_json = decode_json_response(line.substr(0, line.size() - 1));
        REQUIRE(from_binary.objects.size() == from_json.objects.size());
        for (std::size_t k = 0; k < from_json.objects.size(); ++k) {
            CHECK(from_binary.objects[k].first == from_json.objects[k].first);
            CHECK(from_binary.objects[k].count == from_json.objects[k].count);
        }
        check_same_colors(*from_binary.colors, *from_json.colors);
    }
}

TEST_CASE("a load tester reads a scene's answer without its colors, in both encodings", "[protocol][scenes]") {
    std::mt19937_64 rng(20261222);
    const job j = random_scene_of(rng, 5);
    response r;
    r.id = "7";
    r.vertices = j.object_vertices();
    lit_colors c = lit_colors::allocate(j.scene, j.mesh.vertex_count);
    reference_light(j, c);
    for (const scene_object& o : j.objects) r.objects.push_back({o.first, o.vertex_count});
    r.colors = std::move(c);
    // Binary: the envelope alone, its sections skipped unread.
    const parsed_frame f = parse_head(encode_binary_response(r).head);
    const response b = decode_binary_response(f.envelope, lit_colors{});
    CHECK(b.ok);
    CHECK(b.id == "7");
    REQUIRE(b.objects.size() == j.objects.size());
    for (std::size_t k = 0; k < j.objects.size(); ++k) CHECK(b.objects[k].count == j.objects[k].vertex_count);
    // JSON: the skimmer drops the objects' color arrays.
    const std::string line = encode_json_response(r);
    response_skimmer s;
    s.feed(std::string_view(line).substr(0, line.size() - 1));
    CHECK(s.kept() < 400 + 100 * j.objects.size());  // the arrays emptied: "front":[]
    const response k = s.finish();
    CHECK(k.ok);
    CHECK(k.id == "7");
    CHECK(k.vertices == j.object_vertices());
}
