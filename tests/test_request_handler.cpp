// The request handler (core/request_handler.*) without a transport: the op
// an answer carries (so the metrics count a request under the op it asked
// for, and under "unknown" when it could not be read that far), the id it
// echoes, and the answers of the simple ops.
#include <catch2/catch.hpp>

#include <chrono>
#include <future>
#include <string>

#include "fflight/dispatcher.hpp"
#include "fflight/reference_backend.hpp"
#include "fflight/request_handler.hpp"

using namespace fflight;
using namespace std::chrono_literals;

namespace {

struct handler_fixture {
    dispatcher jobs{std::make_unique<reference_backend>(1)};
    request_handler handler{jobs, decode_limits{}, server_info{"test", "reference", {}, {}}};
    handler_fixture() { handler.set_state(service_state::ready); }

    response json(const std::string& text) {
        std::promise<response> answer;
        handler.handle_json(text, {}, [&](response&& r) { answer.set_value(std::move(r)); });
        auto f = answer.get_future();
        REQUIRE(f.wait_for(30s) == std::future_status::ready);
        return f.get();
    }
};

constexpr const char* one_vertex = R"("mesh":{"positions":[0,0,0],"normals":[0,0,1]})";

}  // namespace

TEST_CASE("request_handler: a refused request carries the op it asked for, or unknown", "[handler]") {
    handler_fixture h;
    struct example {
        std::string text;
        op_kind op;
        std::string id;
        error_code code;
    };
    const example examples[] = {
        {R"({"id":[1],"op":"health"})", op_kind::health, "null", error_code::invalid_argument},
        {R"({"id":2,"op":"stats","lights":[]})", op_kind::stats, "2", error_code::invalid_argument},
        {R"({"id":3,"op":"info","extra":1})", op_kind::info, "3", error_code::invalid_argument},
        {R"({"id":4,"lights":[{"spot_cutoff":95}],)" + std::string(one_vertex) + "}", op_kind::light, "4",
         error_code::invalid_argument},
        {R"({"id":5,"op":"light","lights":[{}]})", op_kind::light, "5", error_code::invalid_argument},
        {R"({"id":6,"op":"shade"})", op_kind::unknown, "6", error_code::invalid_argument},
        {R"({"id":7,"op":7})", op_kind::unknown, "7", error_code::invalid_argument},
        {R"({"id":8,"op":"health")", op_kind::unknown, "null", error_code::parse_error},
        {R"([1,2,3])", op_kind::unknown, "null", error_code::invalid_argument},
        {"", op_kind::unknown, "null", error_code::parse_error},
    };
    for (const auto& e : examples) {
        INFO("request: " << e.text);
        const response r = h.json(e.text);
        CHECK_FALSE(r.ok);
        CHECK(r.code == e.code);
        CHECK(r.id == e.id);
        CHECK(to_string(r.op) == to_string(e.op));
    }
}

TEST_CASE("request_handler: the simple ops answer under their own op, and a light job under light", "[handler]") {
    handler_fixture h;
    const response health = h.json(R"({"id":1,"op":"health"})");
    CHECK(health.ok);
    CHECK(health.op == op_kind::health);
    REQUIRE(std::holds_alternative<health_status>(health.body));
    CHECK(std::get<health_status>(health.body).ready);

    const response info = h.json(R"({"id":"i","op":"info"})");
    CHECK(info.ok);
    CHECK(info.op == op_kind::info);
    CHECK(info.id == "\"i\"");
    REQUIRE(std::holds_alternative<server_info>(info.body));
    CHECK(std::get<server_info>(info.body).version == "test");

    const response lit = h.json(R"({"id":3,"lights":[{}],)" + std::string(one_vertex) + "}");
    CHECK(lit.ok);
    CHECK(lit.op == op_kind::light);
    CHECK(lit.vertices == 1);
}

TEST_CASE("request_handler: a request refused before it is read is counted as unknown", "[handler]") {
    const response r = request_handler::failure("9", error(error_code::too_large, "", "over the limit"));
    CHECK(r.op == op_kind::unknown);
    CHECK(r.id == "9");
    CHECK(r.code == error_code::too_large);
    CHECK(to_string(op_kind::unknown) == "unknown");
}
