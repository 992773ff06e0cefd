// A busy answer's retry_after_ms and a light answer's stats.slices, in JSON
// lines and binary frames: written, and read back by the client's decoder.
#include "test_codec_support.hpp"

using namespace fflight;
using namespace fflight::codec_test;

namespace {

response busy_answer(std::uint64_t retry_after_ms) {
    response r = response::failure("9", op_kind::light, error(error_code::busy, "", "queue full"));
    r.retry_after_ms = retry_after_ms;
    return r;
}

response decode_binary(const response& r) {
    const binary_message m = encode_binary_response(r);
    const parsed_frame f = parse_head(m.head);
    lit_colors c = r.colors ? lit_colors::allocate(scene{}, r.colors->vertex_count) : lit_colors{};
    for (std::size_t k = 0; k < m.sections.size() && k < 1; ++k)
        std::memcpy(c.front.data(), m.sections[k].data(), m.sections[k].size());
    return decode_binary_response(f.envelope, std::move(c));
}

}  // namespace

TEST_CASE("a busy answer's retry_after_ms round-trips through JSON and binary", "[protocol][overload]") {
    for (const std::uint64_t ms : {std::uint64_t{1}, std::uint64_t{250}, std::uint64_t{3'600'000}}) {
        const response r = busy_answer(ms);
        const std::string line = encode_json_response(r);
        CHECK(nlohmann::json::parse(line).at("error").at("retry_after_ms") == ms);
        const response j = decode_json_response(line);
        CHECK(j.code == error_code::busy);
        CHECK(j.retry_after_ms == ms);
        const response b = decode_binary(r);
        CHECK(b.code == error_code::busy);
        CHECK(b.retry_after_ms == ms);
        CHECK(nlohmann::json::parse(parse_head(encode_binary_response(r).head).envelope)
                  .at("error")
                  .at("retry_after_ms") == ms);
    }
    // Without a hint (0), none is written and none is read.
    const response none = busy_answer(0);
    CHECK(!nlohmann::json::parse(encode_json_response(none)).at("error").contains("retry_after_ms"));
    CHECK(decode_json_response(encode_json_response(none)).retry_after_ms == 0);
    CHECK(decode_binary(none).retry_after_ms == 0);
}

TEST_CASE("a draining server's notice round-trips through JSON and binary, and only where set",
          "[protocol][overload]") {
    response r = response::failure("null", op_kind::light, error(error_code::unavailable, "", "draining"));
    r.notice = "draining";
    const std::string line = encode_json_response(r);
    CHECK(line.starts_with("{\"id\":null,"));  // what the client's connection looks for first
    CHECK(nlohmann::json::parse(line).at("error").at("notice") == "draining");
    CHECK(decode_json_response(line).notice == "draining");
    CHECK(decode_binary(r).notice == "draining");
    response refused = response::failure("7", op_kind::light, error(error_code::unavailable, "", "shutting down"));
    CHECK(!nlohmann::json::parse(encode_json_response(refused)).at("error").contains("notice"));
    CHECK(decode_json_response(encode_json_response(refused)).notice.empty());
    refused.notice = "draining";
    const response j = decode_json_response(encode_json_response(refused));
    CHECK(j.id == "7");
    CHECK(j.notice == "draining");
    CHECK(decode_binary(refused).notice == "draining");
}

TEST_CASE("a light answer's stats.slices round-trips through JSON and binary", "[protocol][overload]") {
    for (const std::size_t slices : {std::size_t{1}, std::size_t{31}}) {
        response r;
        r.id = "3";
        r.op = op_kind::light;
        r.vertices = 2;
        r.colors = lit_colors::allocate(scene{}, 2);
        r.stats = {5, 6, 1, "fake:0", slices};
        const std::string line = encode_json_response(r);
        CHECK(nlohmann::json::parse(line).at("stats").at("slices") == slices);
        CHECK(decode_json_response(line).stats.slices == slices);
        CHECK(decode_binary(r).stats.slices == slices);
    }
}
