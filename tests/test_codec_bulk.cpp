// json_bulk, the fast path of big JSON jobs and answers: every number form
// read as simdjson's DOM reads it, and anything but the plain case read
// whole with the same errors.
#include "test_codec_support.hpp"

using namespace fflight;
using namespace fflight::codec_test;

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
