// The codec's JSON: requests and responses written and read back
// bit-exactly, the skimmer's view of an answer, fflight bench's report,
// scene files and tokens.
#include "fflight/report_codec.hpp"
#include "fflight/response_skimmer.hpp"
#include "test_codec_support.hpp"

using namespace fflight;
using namespace fflight::codec_test;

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

// ---- fflight bench's report ------------------------------------------------------

TEST_CASE("the bench report: every field under its key, counts as integers, in the order the scripts read",
          "[protocol]") {
    bench_summary b;
    b.servers = {"127.0.0.1:7878", "[::1]:7879"};
    b.open_loop = true;
    b.rate = 5000;
    b.connections = 64;
    b.encoding = "binary";
    b.format = "unorm8";
    b.vertices = 1000;
    b.lights = 3;
    b.seconds = 10;
    b.jobs = 49999;
    b.jobs_per_s = 4999.9;
    b.vertices_per_s = 4999900;
    b.vertex_lights_per_s = 14999700;
    b.mb_per_s_out = 61.25;
    b.mb_per_s_in = 20.5;
    b.latency_ms = {0.125, 0.5, 0.75, 1.5, 2.25, 3.5, 0.625};
    b.latency_uncorrected_ms = {0.0625, 0.25, 0.5, 1.25, 2, 3, 0.375};
    b.errors = {{"busy", 7}, {"timeout", 1}};
    b.reconnects = 2;
    b.drained = 3;
    b.resent = 4;
    b.interrupted = true;
    b.server_mean_queue_us = 12.5;
    b.server_mean_compute_us = 80.25;
    b.server_mean_batch = 1.5;
    b.client_cpu_cores = 0.75;
    b.arrival = "poisson";
    b.seed = 7;
    b.warmup_jobs = 20;
    b.warmup_errors = {{"busy", 2}};
    b.late_after_ms = 50;
    b.sent = 50007;
    b.sent_late = 3;
    b.send_lateness_p99_ms = 1.25;
    b.send_lateness_max_ms = 60.5;
    b.fell_behind = false;
    b.thresholds = {{"p99.9", "ms", 20, 2.25, true}, {"error_rate", "", 0, 0.00016, false}};
    b.intervals = {{0, 5, 25000, 3, 5000, 0.5, 1.5, 3.5}, {5, 5, 24999, 5, 4999.8, 0.5, 1.25, 3.25}};
    b.classes = {{1000, 3, 0.9, 45000, 4500, 0.5, 1.25, 3, {}},
                 {1000000, 3, 0.1, 4999, 499.9, 40, 80.5, 90.25, {{"busy", 7}}}};
    b.exit_status = 3;
    b.reasons = {"threshold error_rate failed"};
    b.start_unix_s = 1766023396.25;
    b.histograms["corrected"] = {"HISTFAAAACl4nJNpmSzMwMDAzAABzFCakYGB2dGSQUfFisUVoK5WbsEEALAHB+A=", 4, 1, 300, 305};
    const std::string text = encode_bench_report(b);
    INFO(text);
    const nlohmann::json j = nlohmann::json::parse(text);
    CHECK(j.size() == 37);
    CHECK(j.at("start_unix_s") == 1766023396.25);
    CHECK(j.at("drained") == 3);
    CHECK(j.at("resent") == 4);
    CHECK(j.at("interrupted") == true);
    CHECK(
        j.at("histograms") ==
        nlohmann::json{
            {"corrected",
             {{"hdr", b.histograms["corrected"].hdr}, {"count", 4}, {"min_ns", 1}, {"max_ns", 300}, {"sum_ns", 305}}}});
    CHECK(j.at("histograms").at("corrected").at("sum_ns").is_number_integer());
    CHECK(j.at("servers") == nlohmann::json::array({"127.0.0.1:7878", "[::1]:7879"}));
    CHECK(j.at("mode") == "open");
    CHECK(j.at("encoding") == "binary");
    CHECK(j.at("format") == "unorm8");
    for (const char* count : {"connections", "vertices", "lights", "jobs", "reconnects"}) {
        INFO(count);
        CHECK(j.at(count).is_number_integer());
    }
    CHECK(j.at("connections") == 64);
    CHECK(j.at("vertices") == 1000);
    CHECK(j.at("lights") == 3);
    CHECK(j.at("jobs") == 49999);
    CHECK(j.at("reconnects") == 2);
    // Fractions stay fractions when whole: "rate": 5000.0, "seconds": 10.0.
    CHECK(j.at("rate").is_number_float());
    CHECK(j.at("rate") == 5000.0);
    CHECK(j.at("seconds").is_number_float());
    CHECK(j.at("seconds") == 10.0);
    CHECK(text.find("\"seconds\": 10.0,") != std::string::npos);
    CHECK(j.at("jobs_per_s") == 4999.9);
    CHECK(j.at("vertices_per_s") == 4999900.0);
    CHECK(j.at("vertex_lights_per_s") == 14999700.0);
    CHECK(j.at("mb_per_s_out") == 61.25);
    CHECK(j.at("mb_per_s_in") == 20.5);
    const auto check_latency = [](const nlohmann::json& l, const latency_summary& x) {
        CHECK(l.size() == 7);
        CHECK(l.at("min") == x.min);
        CHECK(l.at("p50") == x.p50);
        CHECK(l.at("p90") == x.p90);
        CHECK(l.at("p99") == x.p99);
        CHECK(l.at("p999") == x.p999);
        CHECK(l.at("max") == x.max);
        CHECK(l.at("mean") == x.mean);
        CHECK(l.at("p999").is_number_float());
    };
    check_latency(j.at("latency_ms"), b.latency_ms);
    check_latency(j.at("latency_uncorrected_ms"), b.latency_uncorrected_ms);
    CHECK(j.at("errors") == nlohmann::json{{"busy", 7}, {"timeout", 1}});
    CHECK(j.at("errors").at("busy").is_number_integer());
    CHECK(j.at("server_mean_queue_us") == 12.5);
    CHECK(j.at("server_mean_compute_us") == 80.25);
    CHECK(j.at("server_mean_batch") == 1.5);
    CHECK(j.at("client_cpu_cores") == 0.75);
    CHECK(j.at("arrival") == "poisson");
    CHECK(j.at("seed").is_number_integer());
    CHECK(j.at("seed") == 7);
    CHECK(j.at("warmup") == nlohmann::json{{"jobs", 20}, {"errors", {{"busy", 2}}}});
    CHECK(
        j.at("send_lateness") ==
        nlohmann::json{{"late_after_ms", 50.0}, {"sent", 50007}, {"sent_late", 3}, {"p99_ms", 1.25}, {"max_ms", 60.5}});
    CHECK(j.at("send_lateness").at("sent_late").is_number_integer());
    CHECK(j.at("fell_behind") == false);
    REQUIRE(j.at("thresholds").size() == 2);
    CHECK(j.at("thresholds")[0] ==
          nlohmann::json{{"name", "p99.9"}, {"unit", "ms"}, {"limit", 20.0}, {"measured", 2.25}, {"passed", true}});
    CHECK(j.at("thresholds")[1].at("name") == "error_rate");
    CHECK(j.at("thresholds")[1].at("measured") == 0.00016);
    CHECK(j.at("thresholds")[1].at("passed") == false);
    REQUIRE(j.at("intervals").size() == 2);
    CHECK(j.at("intervals")[1] == nlohmann::json{{"start_s", 5.0},
                                                 {"seconds", 5.0},
                                                 {"jobs", 24999},
                                                 {"errors", 5},
                                                 {"jobs_per_s", 4999.8},
                                                 {"p50_ms", 0.5},
                                                 {"p99_ms", 1.25},
                                                 {"max_ms", 3.25}});
    REQUIRE(j.at("classes").size() == 2);
    CHECK(j.at("classes").at(1) == nlohmann::json{{"vertices", 1000000},
                                                  {"lights", 3},
                                                  {"weight", 0.1},
                                                  {"jobs", 4999},
                                                  {"jobs_per_s", 499.9},
                                                  {"p50_ms", 40},
                                                  {"p99_ms", 80.5},
                                                  {"max_ms", 90.25},
                                                  {"errors", {{"busy", 7}}}});
    CHECK(j.at("classes").at(0).at("errors") == nlohmann::json::object());
    CHECK(j.at("verdict") ==
          nlohmann::json{{"exit_status", 3}, {"reasons", nlohmann::json::array({"threshold error_rate failed"})}});
    // Indented by two, keys in the order they have always come (by name),
    // no final newline (fflight prints one).
    CHECK(text.rfind("{\n  \"arrival\": \"poisson\",\n  \"classes\": [\n", 0) == 0);
    CHECK(text.find("\n  ],\n  \"client_cpu_cores\": 0.75,\n  \"connections\": 64,\n") != std::string::npos);
    CHECK(text.find("\"latency_ms\": {\n    \"max\": 3.5,\n    \"mean\": 0.625,\n") != std::string::npos);
    CHECK(text.back() == '}');
    std::vector<std::string> keys;
    for (std::size_t at = text.find("\n  \""); at != std::string::npos; at = text.find("\n  \"", at + 1))
        keys.push_back(text.substr(at + 4, text.find('"', at + 4) - at - 4));
    CHECK(keys.size() == 37);
    CHECK(std::is_sorted(keys.begin(), keys.end()));

    SECTION("a closed loop without errors or servers: mode closed, an empty object and array") {
        bench_summary c;
        const nlohmann::json k = nlohmann::json::parse(encode_bench_report(c));
        CHECK(k.at("mode") == "closed");
        CHECK(k.at("servers") == nlohmann::json::array());
        CHECK(k.at("errors") == nlohmann::json::object());
        CHECK(k.at("arrival").is_null());
        CHECK(k.at("seed").is_null());
        CHECK(k.at("thresholds") == nlohmann::json::array());
        CHECK(k.at("intervals") == nlohmann::json::array());
        CHECK(k.at("classes") == nlohmann::json::array());
        CHECK(k.at("warmup").at("errors") == nlohmann::json::object());
    }
    SECTION("a value that is not finite is null") {
        b.jobs_per_s = std::numeric_limits<double>::quiet_NaN();
        b.mb_per_s_in = std::numeric_limits<double>::infinity();
        const nlohmann::json k = nlohmann::json::parse(encode_bench_report(b));
        CHECK(k.at("jobs_per_s").is_null());
        CHECK(k.at("mb_per_s_in").is_null());
    }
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
