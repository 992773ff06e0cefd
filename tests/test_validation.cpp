// The rules of JOB-FORMAT.md and of LIGHTING.md's "Decisions" section, each
// held to its error code and the exact path of the field concerned, through
// the JSON decoder (and fflight::validate for typed scenes).
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "fflight/job_codec.hpp"
#include "fflight/validate.hpp"
#include "test_support.hpp"

using namespace fflight;
using Catch::Matchers::Contains;

namespace {

// One vertex, valid, followed by `fields` (each ",\"key\":value").
std::string job_json(const std::string& fields = "", const std::string& mesh = "",
                     const std::string& head = R"({"id":1,"op":"light",)") {
    const std::string m = mesh.empty() ? R"("mesh":{"positions":[0,0,0],"normals":[0,0,1]})" : R"("mesh":)" + mesh;
    return head + m + fields + "}";
}

// A job with one vertex and colors, so color_material (`cm`) is valid.
std::string colored_json(const std::string& fields, const std::string& cm = "{}",
                         const std::string& colors = "[1,0,0,1]") {
    return job_json(R"(,"color_material":)" + cm + fields,
                    R"({"positions":[0,0,0],"normals":[0,0,1],"colors":)" + colors + "}");
}

// `n` default lights ("{}") with `last` as the last one.
std::string lights_json(std::size_t n, const std::string& last) {
    std::string s = R"(,"lights":[)";
    for (std::size_t i = 0; i + 1 < n; ++i) s += "{},";
    return s + last + "]";
}

request decode(const std::string& text, const decode_limits& limits = {}) {
    std::string id = "null";
    return decode_json_request(text, false, limits, id);
}

// The error decoding `text` throws, or nothing (then the check fails).
std::optional<error> decode_error(const std::string& text, const decode_limits& limits = {}) {
    try {
        decode(text, limits);
    } catch (const error& e) {
        return e;
    }
    return std::nullopt;
}

}  // namespace

// Checks code, field and (a part of) the message of the error `text` gives.
#define CHECK_REFUSED(text, code_, field_, contains_)                          \
    do {                                                                       \
        const std::string t_ = (text);                                         \
        INFO("request: " << t_);                                               \
        const std::optional<error> e_ = decode_error(t_);                      \
        REQUIRE(e_.has_value());                                               \
        INFO("message: " << e_->what());                                       \
        CHECK(to_string(e_->code()) == to_string(code_));                      \
        CHECK(e_->field() == std::string(field_));                             \
        CHECK_THAT(std::string(e_->what()), Contains(std::string(contains_))); \
    } while (0)

#define CHECK_INVALID(text, field_, contains_) CHECK_REFUSED(text, error_code::invalid_argument, field_, contains_)

#define CHECK_ACCEPTED(text)           \
    do {                               \
        const std::string t_ = (text); \
        INFO("request: " << t_);       \
        CHECK_NOTHROW(decode(t_));     \
    } while (0)

TEST_CASE("shininess and spot exponent must lie in [0,128]", "[protocol]") {
    CHECK_INVALID(job_json(R"(,"material":{"front":{"shininess":-1}})"), "material.front.shininess",
                  "-1 is outside [0,128]");
    CHECK_INVALID(job_json(R"(,"material":{"front":{"shininess":128.5}})"), "material.front.shininess",
                  "128.5 is outside [0,128]");
    CHECK_INVALID(job_json(R"(,"material":{"back":{"shininess":200}})"), "material.back.shininess",
                  "200 is outside [0,128]");
    CHECK_INVALID(job_json(lights_json(3, R"({"spot_exponent":-0.25})")), "lights[2].spot_exponent",
                  "-0.25 is outside [0,128]");
    CHECK_INVALID(job_json(lights_json(1, R"({"spot_exponent":129})")), "lights[0].spot_exponent",
                  "129 is outside [0,128]");

    SECTION("the bounds themselves are valid") {
        CHECK_ACCEPTED(job_json(R"(,"material":{"front":{"shininess":0},"back":{"shininess":128}})"));
        CHECK_ACCEPTED(job_json(lights_json(2, R"({"spot_exponent":0})")));
        CHECK_ACCEPTED(job_json(lights_json(2, R"({"spot_exponent":128,"spot_cutoff":45})")));
        const request r = decode(job_json(R"(,"material":{"front":{"shininess":128}})"));
        CHECK(r.job->scene.front.shininess == 128.0f);
    }
}

TEST_CASE("numbers beyond float32's finite range are refused where they stand", "[protocol]") {
    CHECK_INVALID(job_json(R"(,"material":{"front":{"shininess":1e39}})"), "material.front.shininess",
                  "beyond float32's finite range");
    CHECK_INVALID(job_json(lights_json(2, R"({"spot_exponent":-1e39})")), "lights[1].spot_exponent",
                  "beyond float32's finite range");
    CHECK_INVALID(job_json(R"(,"light_model":{"ambient":[0,1e39,0,1]})"), "light_model.ambient[1]",
                  "1e+39 is beyond float32's finite range");
    CHECK_INVALID(job_json(R"(,"modelview":[1,0,0,0, 0,1e39,0,0, 0,0,1,0, 0,0,0,1])"), "modelview[5]",
                  "beyond float32's finite range");
    CHECK_INVALID(job_json("", R"({"positions":[0,0,0, 1,-1e39,0],"normals":[0,0,1, 0,0,1]})"), "mesh.positions[4]",
                  "beyond float32's finite range");
    CHECK_INVALID(job_json("", R"({"positions":[0,0,0],"normals":[0,0,3.5e38]})"), "mesh.normals[2]",
                  "beyond float32's finite range");
    CHECK_INVALID(colored_json("", "{}", "[1,0,0,1e300]"), "mesh.colors[3]", "beyond float32's finite range");
    SECTION("the largest float32 itself is finite") {
        CHECK_ACCEPTED(job_json("", R"({"positions":[3.4028234e38,0,-3.4028234e38],"normals":[0,0,1]})"));
    }
    SECTION("beyond double's range the text is not JSON we read") {
        CHECK_REFUSED(job_json(R"(,"material":{"front":{"shininess":1e400}})"), error_code::parse_error, "",
                      "invalid JSON");
        CHECK_REFUSED(job_json(R"(,"material":{"front":{"shininess":NaN}})"), error_code::parse_error, "",
                      "invalid JSON");
    }
}

TEST_CASE("spot cutoff must lie in [0,90] or be exactly 180", "[protocol]") {
    CHECK_INVALID(job_json(lights_json(4, R"({"spot_cutoff":95})")), "lights[3].spot_cutoff",
                  "95 is outside [0,90] and is not 180");
    CHECK_INVALID(job_json(lights_json(1, R"({"spot_cutoff":-1})")), "lights[0].spot_cutoff", "-1");
    CHECK_INVALID(job_json(lights_json(1, R"({"spot_cutoff":90.5})")), "lights[0].spot_cutoff", "90.5");
    CHECK_INVALID(job_json(lights_json(1, R"({"spot_cutoff":179.9})")), "lights[0].spot_cutoff", "179.9");
    CHECK_INVALID(job_json(lights_json(1, R"({"spot_cutoff":181})")), "lights[0].spot_cutoff", "181");
    CHECK_INVALID(job_json(lights_json(1, R"({"spot_cutoff":1e39})")), "lights[0].spot_cutoff",
                  "beyond float32's finite range");

    SECTION("0, 90 and 180 are valid") {
        CHECK_ACCEPTED(job_json(lights_json(1, R"({"spot_cutoff":0})")));
        CHECK_ACCEPTED(job_json(lights_json(1, R"({"spot_cutoff":90})")));
        CHECK_ACCEPTED(job_json(lights_json(1, R"({"spot_cutoff":180})")));
        const request r = decode(job_json(lights_json(2, R"({"spot_cutoff":90})")));
        CHECK(r.job->scene.lights[1].spot_cutoff == 90.0f);
    }
}

TEST_CASE("attenuation coefficients are each >= 0 and not all 0", "[protocol]") {
    CHECK_INVALID(job_json(lights_json(1, R"({"attenuation":[1,-0.5,0]})")), "lights[0].attenuation", "-0.5, below 0");
    CHECK_INVALID(job_json(lights_json(2, R"({"attenuation":[-1,0,0]})")), "lights[1].attenuation", "below 0");
    CHECK_INVALID(job_json(lights_json(2, R"({"attenuation":[0,0,-1e-30]})")), "lights[1].attenuation", "below 0");
    CHECK_INVALID(job_json(lights_json(3, R"({"attenuation":[0,0,0]})")), "lights[2].attenuation",
                  "all three coefficients are 0");
    CHECK_INVALID(job_json(lights_json(1, R"({"attenuation":[-0.0,0,0]})")), "lights[0].attenuation",
                  "all three coefficients are 0");
    SECTION("any one nonzero coefficient is enough") {
        CHECK_ACCEPTED(job_json(lights_json(1, R"({"attenuation":[0,0,0.5]})")));
        CHECK_ACCEPTED(job_json(lights_json(1, R"({"attenuation":[0,2,0]})")));
    }
}

TEST_CASE("the modelview must be affine and invertible", "[protocol]") {
    CHECK_INVALID(job_json(R"(,"modelview":[1,0,0,0, 0,1,0,0, 0,0,0,0, 0,0,0,1])"), "modelview", "not invertible");
    // Rank 2 with no zero column: the third column is the sum of the others.
    CHECK_INVALID(job_json(R"(,"modelview":[1,2,3,0, 4,5,6,0, 5,7,9,0, 1,1,1,1])"), "modelview", "not invertible");
    // Invertible in principle, but its inverse overflows float32.
    CHECK_INVALID(job_json(R"(,"modelview":[1e-39,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1])"), "modelview", "not invertible");
    CHECK_INVALID(job_json(R"(,"modelview":[1,0,0,0.5, 0,1,0,0, 0,0,1,0, 0,0,0,1])"), "modelview", "projective");
    CHECK_INVALID(job_json(R"(,"modelview":[1,0,0,0, 0,1,0,0, 0,0,1,-1, 0,0,0,1])"), "modelview", "projective");
    CHECK_INVALID(job_json(R"(,"modelview":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,0])"), "modelview", "projective");
    SECTION("an affine modelview with w != 1 and a translation is valid") {
        const request r = decode(job_json(R"(,"modelview":[2,0,0,0, 0,0.5,0,0, 0,0,-1,0, 3,4,5,2])"));
        CHECK(r.job->scene.modelview[3][0] == 3.0f);
        CHECK(r.job->scene.modelview[3][3] == 2.0f);
        CHECK(r.job->scene.modelview[1][1] == 0.5f);
    }
}

TEST_CASE("arrays have their lengths", "[protocol]") {
    CHECK_INVALID(job_json(R"(,"modelview":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0])"), "modelview",
                  "expected 16 numbers (column-major, as glLoadMatrixf), got 15");
    CHECK_INVALID(job_json(R"(,"modelview":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1,0])"), "modelview", "got 17");
    CHECK_INVALID(job_json(R"(,"material":{"front":{"diffuse":[1,0,0]}})"), "material.front.diffuse",
                  "expected 4 numbers, got 3");
    CHECK_INVALID(job_json(R"(,"material":{"back":{"emission":[1,0,0,1,1]}})"), "material.back.emission",
                  "expected 4 numbers, got 5");
    CHECK_INVALID(job_json(lights_json(2, R"({"position":[0,0,1]})")), "lights[1].position",
                  "expected 4 numbers, got 3");
    CHECK_INVALID(job_json(lights_json(1, R"({"spot_direction":[0,0,-1,0]})")), "lights[0].spot_direction",
                  "expected 3 numbers, got 4");
    CHECK_INVALID(job_json(lights_json(1, R"({"attenuation":[1,0]})")), "lights[0].attenuation",
                  "expected 3 numbers, got 2");
    CHECK_INVALID(job_json(R"(,"light_model":{"ambient":[]})"), "light_model.ambient", "expected 4 numbers, got 0");
    CHECK_INVALID(job_json("", R"({"positions":[0,0,0,1],"normals":[0,0,1,0]})"), "mesh.positions",
                  "4 numbers is not 3 per vertex");
    CHECK_INVALID(job_json("", R"({"positions":[0,0,0, 1,1,1],"normals":[0,0,1]})"), "mesh.normals", "expected 6");
    CHECK_INVALID(job_json("", R"({"positions":[0,0,0],"normals":[0,0,1, 0,0,1]})"), "mesh.normals", "expected 3");
    CHECK_INVALID(job_json(R"(,"color_material":{})", R"({"positions":[0,0,0],"normals":[0,0,1],"colors":[1,0,0]})"),
                  "mesh.colors", "expected 4 (RGBA)");
    CHECK_INVALID(job_json(R"(,"color_material":{})",
                           R"({"positions":[0,0,0, 1,1,1],"normals":[0,0,1, 0,0,1],"colors":[1,0,0,1]})"),
                  "mesh.colors", "expected 8 (RGBA)");
}

TEST_CASE("the mesh's arrays are required, and colors go with color_material", "[protocol]") {
    CHECK_INVALID(R"({"id":1,"op":"light"})", "mesh", "required for op \"light\"");
    CHECK_INVALID(R"({"id":1})", "mesh", "required");
    CHECK_INVALID(job_json("", R"({"normals":[0,0,1]})"), "mesh.positions", "required");
    CHECK_INVALID(job_json("", R"({"positions":[0,0,0]})"), "mesh.normals", "required");
    CHECK_INVALID(job_json("", R"({"positions":[0,0,0],"normals":[0,0,1],"colors":[1,0,0,1]})"), "mesh.colors",
                  "without color_material");
    CHECK_INVALID(job_json(R"(,"color_material":{"mode":"diffuse"})"), "mesh.colors",
                  "required when color_material is present");
    SECTION("with both it is valid") {
        const request r = decode(colored_json(R"(,"light_model":{"two_side":true})"));
        REQUIRE(r.job->scene.color_material.has_value());
        CHECK(r.job->scene.color_material->face == face::front_and_back);
        CHECK(r.job->scene.color_material->mode == color_material_mode::ambient_and_diffuse);
        CHECK(r.job->mesh.color_data()[0] == 1.0f);
        CHECK(r.job->mesh.color_data()[3] == 1.0f);
    }
}

TEST_CASE("unknown fields are refused at every level, with their paths", "[protocol]") {
    CHECK_INVALID(job_json(R"(,"modelveiw":[])"), "modelveiw", "unknown field");
    CHECK_INVALID(job_json(R"(,"material":{"side":{}})"), "material.side", "unknown field");
    CHECK_INVALID(job_json(R"(,"material":{"front":{"shine":3}})"), "material.front.shine", "unknown field");
    CHECK_INVALID(job_json(R"(,"material":{"back":{"Diffuse":[1,1,1,1]}})"), "material.back.Diffuse", "unknown field");
    CHECK_INVALID(job_json(lights_json(1, R"({"cutoff":45})")), "lights[0].cutoff", "unknown field");
    CHECK_INVALID(job_json(lights_json(3, R"({"enabled":true})")), "lights[2].enabled", "unknown field");
    CHECK_INVALID(job_json(R"(,"light_model":{"twoside":true})"), "light_model.twoside", "unknown field");
    CHECK_INVALID(colored_json("", R"({"faces":"front"})"), "color_material.faces", "unknown field");
    CHECK_INVALID(job_json(R"(,"output":{"clamped":false})"), "output.clamped", "unknown field");
    CHECK_INVALID(job_json("", R"({"positions":[0,0,0],"normals":[0,0,1],"texcoords":[0,0]})"), "mesh.texcoords",
                  "unknown field");
}

TEST_CASE("values of the wrong type are refused with their paths", "[protocol]") {
    CHECK_INVALID(job_json(R"(,"material":{"front":{"shininess":"12"}})"), "material.front.shininess",
                  "expected a number, got a string");
    CHECK_INVALID(job_json(R"(,"normalize":1)"), "normalize", "expected true or false, got a number");
    CHECK_INVALID(job_json(R"(,"rescale_normal":"yes")"), "rescale_normal", "expected true or false, got a string");
    CHECK_INVALID(job_json(R"(,"lights":{})"), "lights", "expected an array, got an object");
    CHECK_INVALID(job_json(R"(,"lights":[[]])"), "lights[0]", "expected an object, got an array");
    CHECK_INVALID(job_json(R"(,"material":[])"), "material", "expected an object, got an array");
    CHECK_INVALID(job_json(R"(,"material":{"front":null})"), "material.front", "expected an object, got null");
    CHECK_INVALID(job_json(R"(,"modelview":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,true])"), "modelview[15]",
                  "expected a number, got true or false");
    CHECK_INVALID(job_json(R"(,"light_model":{"ambient":[0,0,"0",1]})"), "light_model.ambient[2]",
                  "expected a number, got a string");
    CHECK_INVALID(job_json(R"(,"light_model":{"local_viewer":null})"), "light_model.local_viewer",
                  "expected true or false, got null");
    CHECK_INVALID(job_json(lights_json(2, R"({"spot_direction":[0,0,[1]]})")), "lights[1].spot_direction[2]",
                  "expected a number, got an array");
    CHECK_INVALID(job_json(R"(,"output":{"clamp":0})"), "output.clamp", "expected true or false");
    CHECK_INVALID(job_json(R"(,"output":{"format":1})"), "output.format", "expected a string, got a number");
    CHECK_INVALID(job_json(R"(,"color_material":[])"), "color_material", "expected an object");
    CHECK_INVALID(job_json("", R"([0,0,0])"), "mesh", "expected an object, got an array");
    CHECK_INVALID(job_json("", R"({"positions":{},"normals":[0,0,1]})"), "mesh.positions", "expected an array");
    CHECK_INVALID(job_json("", R"({"positions":[0,"0",0],"normals":[0,0,1]})"), "mesh.positions[1]",
                  "expected a number, got a string");
    CHECK_INVALID(job_json("", R"({"positions":[0,0,0],"normals":[0,0,null]})"), "mesh.normals[2]",
                  "expected a number, got null");
    CHECK_INVALID(R"({"id":1,"op":7})", "op", "expected a string, got a number");
}

TEST_CASE("enumerations take only their documented names", "[protocol]") {
    CHECK_INVALID(job_json(R"(,"light_model":{"color_control":"separate"})"), "light_model.color_control",
                  R"("separate" is not one of "single_color", "separate_specular_color")");
    CHECK_INVALID(job_json(R"(,"light_model":{"color_control":"SINGLE_COLOR"})"), "light_model.color_control",
                  "is not one of");
    CHECK_INVALID(colored_json("", R"({"face":"both"})"), "color_material.face",
                  R"("both" is not one of "front", "back", "front_and_back")");
    CHECK_INVALID(colored_json("", R"({"mode":"diffuse_and_ambient"})"), "color_material.mode",
                  R"("diffuse_and_ambient" is not one of "emission")");
    CHECK_INVALID(job_json(R"(,"output":{"format":"float16"})"), "output.format",
                  R"("float16" is not one of "float32", "unorm8")");
    CHECK_INVALID(job_json("", "", R"({"id":1,"op":"lite",)"), "op",
                  R"("lite" is not one of "light", "health", "info", "stats")");

    SECTION("every documented name is accepted") {
        for (const char* cc : {"single_color", "separate_specular_color"}) {
            CHECK_ACCEPTED(job_json(std::string(R"(,"light_model":{"color_control":")") + cc + "\"}"));
        }
        for (const char* f : {"front", "back", "front_and_back"}) {
            for (const char* m : {"emission", "ambient", "diffuse", "specular", "ambient_and_diffuse"}) {
                const std::string cm = std::string(R"({"face":")") + f + R"(","mode":")" + m + "\"}";
                CHECK_ACCEPTED(colored_json("", cm));
            }
        }
        const request r = decode(job_json(R"(,"output":{"format":"unorm8","clamp":true})"));
        CHECK(r.job->scene.output.format == color_format::unorm8);
    }
}

TEST_CASE("unorm8 output needs clamping", "[protocol]") {
    CHECK_INVALID(job_json(R"(,"output":{"format":"unorm8","clamp":false})"), "output.format",
                  "unorm8 colors need clamped output");
    CHECK_INVALID(job_json(R"(,"output":{"clamp":false,"format":"unorm8"})"), "output.format", "clamp");
    CHECK_ACCEPTED(job_json(R"(,"output":{"format":"float32","clamp":false})"));
}

TEST_CASE("health, info and stats take no job fields", "[protocol]") {
    CHECK_INVALID(R"({"id":1,"op":"health","lights":[]})", "lights", R"(op "health" takes no job fields)");
    CHECK_INVALID(R"({"id":1,"op":"info","mesh":{"positions":[],"normals":[]}})", "mesh",
                  R"(op "info" takes no job fields)");
    CHECK_INVALID(R"({"op":"stats","id":1,"normalize":true})", "normalize", R"(op "stats" takes no job fields)");
    SECTION("with none they are accepted, with no job") {
        for (const auto& [text, op] :
             {std::pair{R"({"id":1,"op":"health"})", op_kind::health},
              std::pair{R"({"op":"info","id":"x"})", op_kind::info}, std::pair{R"({"op":"stats"})", op_kind::stats}}) {
            INFO(text);
            const request r = decode(text);
            CHECK(r.op == op);
            CHECK(r.job == nullptr);
        }
    }
}

TEST_CASE("too many lights or vertices is too_large", "[protocol]") {
    decode_limits limits;
    limits.max_lights = 2;
    limits.max_vertices = 2;
    const std::string two_vertices = R"({"positions":[0,0,0, 1,1,1],"normals":[0,0,1, 0,0,1]})";
    const std::string three_vertices = R"({"positions":[0,0,0, 1,1,1, 2,2,2],"normals":[0,0,1, 0,0,1, 0,0,1]})";

    auto e = decode_error(job_json(R"(,"lights":[{},{},{}])"), limits);
    REQUIRE(e);
    CHECK(e->code() == error_code::too_large);
    CHECK(e->field() == "lights");
    CHECK_THAT(std::string(e->what()), Contains("3 lights is over the limit of 2"));

    e = decode_error(job_json("", three_vertices), limits);
    REQUIRE(e);
    CHECK(e->code() == error_code::too_large);
    CHECK(e->field() == "mesh.positions");
    CHECK_THAT(std::string(e->what()), Contains("3 vertices is over the limit of 2"));

    SECTION("at the limits the job is accepted") {
        const request r = decode(job_json(R"(,"lights":[{},{}])", two_vertices), limits);
        CHECK(r.job->scene.lights.size() == 2);
        CHECK(r.job->mesh.vertex_count == 2);
    }
}

TEST_CASE("what is not a JSON object request is refused", "[protocol]") {
    CHECK_REFUSED(R"({"id":1,)", error_code::parse_error, "", "invalid JSON");
    CHECK_REFUSED("", error_code::parse_error, "", "invalid JSON");
    CHECK_REFUSED(R"({"id":1} {"id":2})", error_code::parse_error, "", "invalid JSON");
    CHECK_REFUSED(R"({"id":1,"op":'health'})", error_code::parse_error, "", "invalid JSON");
    CHECK_INVALID(R"([{"id":1}])", "", "a request is a JSON object, not an array");
    CHECK_INVALID("17", "", "a request is a JSON object, not a number");
    CHECK_INVALID(R"("health")", "", "a request is a JSON object, not a string");
}

TEST_CASE("the id is a string or a number", "[protocol]") {
    CHECK_INVALID(R"({"id":[1],"op":"health"})", "id", "expected a string or a number, got an array");
    CHECK_INVALID(R"({"id":{"n":1},"op":"health"})", "id", "got an object");
    CHECK_INVALID(R"({"id":true,"op":"health"})", "id", "got true or false");
    CHECK_INVALID(R"({"id":null,"op":"health"})", "id", "got null");

    SECTION("the id is known to an error that comes after it") {
        std::string id = "null";
        CHECK_THROWS_AS(
            decode_json_request(job_json(lights_json(4, R"({"spot_cutoff":95})"), "", R"({"id":"q7",)"), false, {}, id),
            error);
        CHECK(id == "\"q7\"");
        id = "null";
        CHECK_THROWS_AS(decode_json_request(R"({"op":"lite","id":-12.5})", false, {}, id), error);
        CHECK(id == "-12.5");
    }
    SECTION("without an id the request is still read") {
        const request r = decode(R"({"op":"health"})");
        CHECK(r.id == "null");
    }
}

TEST_CASE("valid edge cases are accepted", "[protocol]") {
    SECTION("an empty lights array") {
        const request r = decode(job_json(R"(,"lights":[])"));
        CHECK(r.job->scene.lights.empty());
    }
    SECTION("no lights field means no lights") {
        const request r = decode(job_json());
        CHECK(r.job->scene.lights.empty());
    }
    SECTION("0 vertices") {
        const request r = decode(job_json("", R"({"positions":[],"normals":[]})"));
        CHECK(r.job->mesh.vertex_count == 0);
    }
    SECTION("0 vertices with color material and (no) colors") {
        const request r = decode(
            job_json(R"(,"color_material":{"mode":"emission"})", R"({"positions":[],"normals":[],"colors":[]})"));
        CHECK(r.job->mesh.vertex_count == 0);
        CHECK(r.job->scene.color_material.has_value());
    }
    SECTION("fields in any order, mesh last") {
        const request r = decode(R"({"lights":[{"spot_cutoff":90}],"op":"light","normalize":true,"id":"z",)"
                                 R"("mesh":{"normals":[0,1,0],"positions":[4,5,6]}})");
        CHECK(r.id == "\"z\"");
        CHECK(r.job->scene.normalize);
        CHECK(r.job->mesh.position_data()[0] == 4.0f);
        CHECK(r.job->mesh.normal_data()[1] == 1.0f);
    }
}

TEST_CASE("light i takes GL's defaults for light i", "[protocol]") {
    const request r = decode(job_json(R"(,"lights":[{},{},{"diffuse":[0,0.5,0,1]},{"specular":[1,0,0,1]}])"));
    const auto& l = r.job->scene.lights;
    REQUIRE(l.size() == 4);
    CHECK(l[0].diffuse == glm::vec4(1.0f));
    CHECK(l[0].specular == glm::vec4(1.0f));
    CHECK(l[0].ambient == glm::vec4(0, 0, 0, 1));
    for (std::size_t i = 1; i < 4; ++i) {
        INFO("light " << i);
        CHECK(l[i].ambient == glm::vec4(0, 0, 0, 1));
        CHECK(l[i].position == glm::vec4(0, 0, 1, 0));
        CHECK(l[i].spot_direction == glm::vec3(0, 0, -1));
        CHECK(l[i].spot_exponent == 0.0f);
        CHECK(l[i].spot_cutoff == 180.0f);
        CHECK(l[i].attenuation == glm::vec3(1, 0, 0));
    }
    CHECK(l[1].diffuse == glm::vec4(0, 0, 0, 1));
    CHECK(l[1].specular == glm::vec4(0, 0, 0, 1));
    CHECK(l[2].diffuse == glm::vec4(0, 0.5f, 0, 1));
    CHECK(l[2].specular == glm::vec4(0, 0, 0, 1));
    CHECK(l[3].diffuse == glm::vec4(0, 0, 0, 1));
    CHECK(l[3].specular == glm::vec4(1, 0, 0, 1));
}

TEST_CASE("each material property defaults separately; back defaults to GL, not to front", "[protocol]") {
    const request r = decode(job_json(
        R"(,"material":{"front":{"diffuse":[1,0,0,1],"shininess":7,"specular":[1,1,1,1]},"back":{"ambient":[0,0,1,1]}})"));
    const scene& s = r.job->scene;
    CHECK(s.front.diffuse == glm::vec4(1, 0, 0, 1));
    CHECK(s.front.specular == glm::vec4(1.0f));
    CHECK(s.front.shininess == 7.0f);
    CHECK(s.front.ambient == glm::vec4(0.2f, 0.2f, 0.2f, 1));
    CHECK(s.front.emission == glm::vec4(0, 0, 0, 1));
    CHECK(s.back.ambient == glm::vec4(0, 0, 1, 1));
    CHECK(s.back.diffuse == glm::vec4(0.8f, 0.8f, 0.8f, 1));
    CHECK(s.back.specular == glm::vec4(0, 0, 0, 1));
    CHECK(s.back.shininess == 0.0f);

    SECTION("and everything absent is GL's default") {
        const request d = decode(job_json());
        const scene& t = d.job->scene;
        CHECK(t.modelview == glm::mat4(1.0f));
        CHECK(!t.normalize);
        CHECK(!t.rescale_normal);
        CHECK(t.light_model.ambient == glm::vec4(0.2f, 0.2f, 0.2f, 1));
        CHECK(!t.light_model.local_viewer);
        CHECK(!t.light_model.two_side);
        CHECK(t.light_model.color_control == color_control::single_color);
        CHECK(!t.color_material.has_value());
        CHECK(t.output.clamp);
        CHECK(t.output.format == color_format::float32);
    }
}

TEST_CASE("JOB-FORMAT.md's example request is valid", "[protocol]") {
    const std::string example = R"({
      "id": 17, "op": "light",
      "mesh": {"positions": [0.0, 0.0, 0.0,  1.0, 2.0, 3.0],
               "normals":   [0.0, 0.0, 1.0,  0.0, 0.7071, 0.7071],
               "colors":    [1, 0, 0, 1,  0, 1, 0, 1]},
      "modelview": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1],
      "normalize": false, "rescale_normal": false,
      "material": {
        "front": {"emission": [0,0,0,1], "ambient": [0.2,0.2,0.2,1],
                  "diffuse": [0.8,0.8,0.8,1], "specular": [0,0,0,1], "shininess": 0},
        "back":  {"diffuse": [0.2,0.9,0.3,1]}},
      "lights": [
        {"ambient": [0,0,0,1], "diffuse": [1,1,1,1], "specular": [1,1,1,1],
         "position": [0,0,1,0], "spot_direction": [0,0,-1],
         "spot_exponent": 0, "spot_cutoff": 180, "attenuation": [1,0,0]}],
      "light_model": {"ambient": [0.2,0.2,0.2,1], "local_viewer": false,
                      "two_side": false, "color_control": "single_color"},
      "color_material": {"face": "front_and_back", "mode": "ambient_and_diffuse"},
      "output": {"clamp": true}
    })";
    const request r = decode(example);
    CHECK(r.id == "17");
    CHECK(r.op == op_kind::light);
    REQUIRE(r.job);
    CHECK(r.job->mesh.vertex_count == 2);
    CHECK(r.job->mesh.normal_data()[4] == 0.7071f);
    CHECK(r.job->mesh.color_data()[5] == 1.0f);
    CHECK(r.job->scene.back.diffuse == glm::vec4(0.2f, 0.9f, 0.3f, 1));
    CHECK(r.job->scene.back.ambient == glm::vec4(0.2f, 0.2f, 0.2f, 1));
    CHECK(r.job->scene.lights.size() == 1);
}

// ---- fflight::validate on typed state ----------------------------------------

namespace {

std::optional<error> validate_error(const scene& s) {
    try {
        validate(s);
    } catch (const error& e) {
        return e;
    }
    return std::nullopt;
}

}  // namespace

#define CHECK_SCENE_INVALID(s, field_, contains_)                              \
    do {                                                                       \
        const std::optional<error> e_ = validate_error(s);                     \
        REQUIRE(e_.has_value());                                               \
        INFO("message: " << e_->what());                                       \
        CHECK(e_->code() == error_code::invalid_argument);                     \
        CHECK(e_->field() == std::string(field_));                             \
        CHECK_THAT(std::string(e_->what()), Contains(std::string(contains_))); \
    } while (0)

TEST_CASE("validate refuses NaN, infinities and out-of-range state in typed scenes", "[protocol]") {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    scene s;
    s.lights = {light::gl_default(0), light::gl_default(1), light::gl_default(2)};
    CHECK_NOTHROW(validate(s));

    SECTION("NaN shininess") {
        s.front.shininess = nan;
        CHECK_SCENE_INVALID(s, "material.front.shininess", "NaN is not a finite number");
    }
    SECTION("infinite spot exponent") {
        s.lights[2].spot_exponent = inf;
        CHECK_SCENE_INVALID(s, "lights[2].spot_exponent", "infinity is not a finite number");
    }
    SECTION("NaN spot cutoff") {
        s.lights[1].spot_cutoff = nan;
        CHECK_SCENE_INVALID(s, "lights[1].spot_cutoff", "NaN");
    }
    SECTION("spot cutoff 95") {
        s.lights[1].spot_cutoff = 95.0f;
        CHECK_SCENE_INVALID(s, "lights[1].spot_cutoff", "95 is outside [0,90] and is not 180");
    }
    SECTION("a NaN component in a back material color") {
        s.back.specular.b = nan;
        CHECK_SCENE_INVALID(s, "material.back.specular", "component 2 is NaN");
    }
    SECTION("an infinite light position") {
        s.lights[0].position.w = -inf;
        CHECK_SCENE_INVALID(s, "lights[0].position", "component 3 is -infinity");
    }
    SECTION("a NaN spot direction") {
        s.lights[2].spot_direction.x = nan;
        CHECK_SCENE_INVALID(s, "lights[2].spot_direction", "component 0 is NaN");
    }
    SECTION("a NaN attenuation") {
        s.lights[1].attenuation.y = nan;
        CHECK_SCENE_INVALID(s, "lights[1].attenuation", "NaN");
    }
    SECTION("a NaN scene ambient") {
        s.light_model.ambient.a = nan;
        CHECK_SCENE_INVALID(s, "light_model.ambient", "component 3 is NaN");
    }
    SECTION("a NaN in the modelview") {
        s.modelview[2][1] = nan;
        CHECK_SCENE_INVALID(s, "modelview", "element 9 is NaN");
    }
    SECTION("a singular modelview") {
        s.modelview[1] = s.modelview[0];
        CHECK_SCENE_INVALID(s, "modelview", "not invertible");
    }
    SECTION("a projective modelview") {
        s.modelview[0][3] = 1.0f;
        CHECK_SCENE_INVALID(s, "modelview", "projective");
    }
    SECTION("unorm8 without clamping") {
        s.output.format = color_format::unorm8;
        s.output.clamp = false;
        CHECK_SCENE_INVALID(s, "output.format", "unorm8");
    }
}

TEST_CASE("validate checks the job's vertex arrays", "[protocol]") {
    scene s;
    s.lights = {light::gl_default(0)};
    job j;
    j.scene = s;
    j.mesh = mesh::allocate(5, false);
    for (std::size_t i = 0; i < 15; ++i) {
        j.mesh.position_data()[i] = static_cast<float>(i);
        j.mesh.normal_data()[i] = i % 3 == 2 ? 1.0f : 0.0f;
    }
    CHECK_NOTHROW(validate(j));

    auto refused = [&](const std::string& field, const std::string& contains) {
        try {
            validate(j);
            FAIL("accepted");
        } catch (const error& e) {
            CHECK(e.code() == error_code::invalid_argument);
            CHECK(e.field() == field);
            CHECK_THAT(std::string(e.what()), Contains(contains));
        }
    };
    SECTION("a NaN normal") {
        j.mesh.normal_data()[7] = std::numeric_limits<float>::quiet_NaN();
        refused("mesh.normals[7]", "NaN is not a finite number");
    }
    SECTION("an infinite position") {
        j.mesh.position_data()[14] = -std::numeric_limits<float>::infinity();
        refused("mesh.positions[14]", "-infinity is not a finite number");
    }
    SECTION("NaN in the padding past the last vertex does not count") {
        j.mesh.normal_data()[15] = std::numeric_limits<float>::quiet_NaN();
        CHECK_NOTHROW(validate(j));
    }
    SECTION("color material without colors") {
        j.scene.color_material = color_material{};
        refused("mesh.colors", "required when color_material is present");
    }
    SECTION("colors without color material") {
        job k;
        k.scene = s;
        k.mesh = mesh::allocate(1, true);
        std::fill_n(k.mesh.position_data(), 3, 0.0f);
        std::fill_n(k.mesh.normal_data(), 3, 0.0f);
        std::fill_n(k.mesh.color_data(), 4, 1.0f);
        CHECK_THROWS_WITH(validate(k), Contains("without color_material"));
        k.scene.color_material = color_material{};
        CHECK_NOTHROW(validate(k));
        k.mesh.color_data()[2] = std::numeric_limits<float>::infinity();
        try {
            validate(k);
            FAIL("accepted");
        } catch (const error& e) {
            CHECK(e.field() == "mesh.colors[2]");
        }
    }
}

TEST_CASE("validate_finite names the first non-finite element", "[protocol]") {
    std::vector<float> v(12, 0.5f);
    CHECK_NOTHROW(validate_finite(v, "mesh.normals"));
    CHECK_NOTHROW(validate_finite({}, "mesh.normals"));
    for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                      -std::numeric_limits<float>::infinity()}) {
        INFO("value " << bad);
        v[7] = bad;
        try {
            validate_finite(v, "mesh.normals");
            FAIL("accepted");
        } catch (const error& e) {
            CHECK(e.code() == error_code::invalid_argument);
            CHECK(e.field() == "mesh.normals[7]");
            CHECK_THAT(std::string(e.what()), Contains(format_number(bad) + " is not a finite number"));
        }
        v[10] = bad;  // a later one too: the first is named
        try {
            validate_finite(v, "mesh.normals");
            FAIL("accepted");
        } catch (const error& e) {
            CHECK(e.field() == "mesh.normals[7]");
        }
        v[10] = 0.5f;
    }
    CHECK(format_number(std::numeric_limits<double>::quiet_NaN()) == "NaN");
    CHECK(format_number(-std::numeric_limits<double>::infinity()) == "-infinity");
    CHECK(format_number(95.0) == "95");
    CHECK(format_number(-0.5) == "-0.5");
}
