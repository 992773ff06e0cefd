// Binary frames: requests and responses written and read back bit-exactly,
// and each malformed frame refused with its code and field.
#include "test_codec_support.hpp"

using namespace fflight;
using namespace fflight::codec_test;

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
    CHECK(parse(header_bytes("FFLB", 1, 9, 10, 0)).section_count == 9);  // a scene's sections: 3 an object
    CHECK_ERROR(parse(header_bytes("FFLB", 1, 0xffff, 10, 0)), error_code::parse_error, "",
                "at most " + std::to_string(binary::max_sections));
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
    // A second positions section starts a scene's second object.
    CHECK_ERROR(check_binary_request({sec(k::positions, 12), sec(k::normals, 12), sec(k::positions, 12)}, limits),
                error_code::invalid_argument, "objects[1].mesh.normals", "required");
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
