// A job's scheduling fields, priority and deadline_ms (JOB-FORMAT.md
// "Scheduling a job"), in JSON requests and binary envelopes: read, and
// refused with invalid_argument naming the field.
#include "test_codec_support.hpp"

using namespace fflight;
using namespace fflight::codec_test;

namespace {

const std::string mesh_text = R"("mesh":{"positions":[0,0,0],"normals":[0,0,1]})";

request json_with(const std::string& fields) { return decode("{" + fields + "," + mesh_text + "}"); }

request binary_with(const std::string& fields) {
    std::string id = "null";
    return decode_binary_request("{\"id\":1," + fields + "}", mesh::allocate(1, false), {}, id);
}

}  // namespace

TEST_CASE("priority and deadline_ms are read from JSON requests and binary envelopes", "[protocol][schedule]") {
    for (const auto& read : {json_with, binary_with}) {
        const request plain = read(R"("id":2)");
        CHECK(plain.priority == job_priority::normal);
        CHECK(!plain.deadline);
        CHECK(read(R"("priority":"high")").priority == job_priority::high);
        CHECK(read(R"("priority":"normal")").priority == job_priority::normal);
        CHECK(read(R"("priority":"low")").priority == job_priority::low);
        const request r = read(R"("priority":"low","deadline_ms":250)");
        REQUIRE(r.deadline);
        CHECK(r.deadline->count() == 250'000);
        CHECK(read(R"("deadline_ms":0.5)").deadline->count() == 500);
        CHECK(read(R"("deadline_ms":3600000)").deadline->count() == max_deadline_ms * 1000);
    }
}

TEST_CASE("bad priority and deadline_ms values are invalid_argument naming the field", "[protocol][schedule]") {
    for (const auto& read : {json_with, binary_with}) {
        CHECK_ERROR(read(R"("priority":"urgent")"), error_code::invalid_argument, "priority", "urgent");
        CHECK_ERROR(read(R"("priority":1)"), error_code::invalid_argument, "priority", "");
        CHECK_ERROR(read(R"("priority":null)"), error_code::invalid_argument, "priority", "");
        CHECK_ERROR(read(R"("deadline_ms":"5")"), error_code::invalid_argument, "deadline_ms", "a number");
        CHECK_ERROR(read(R"("deadline_ms":"NaN")"), error_code::invalid_argument, "deadline_ms", "a number");
        CHECK_ERROR(read(R"("deadline_ms":null)"), error_code::invalid_argument, "deadline_ms", "a number");
        CHECK_ERROR(read(R"("deadline_ms":-1)"), error_code::invalid_argument, "deadline_ms", "positive");
        CHECK_ERROR(read(R"("deadline_ms":0)"), error_code::invalid_argument, "deadline_ms", "positive");
        CHECK_ERROR(read(R"("deadline_ms":-0.0)"), error_code::invalid_argument, "deadline_ms", "positive");
        CHECK_ERROR(read(R"("deadline_ms":3600001)"), error_code::invalid_argument, "deadline_ms", "at most");
        CHECK_ERROR(read(R"("deadline_ms":1e300)"), error_code::invalid_argument, "deadline_ms", "at most");
        CHECK_ERROR(read(R"("deadline_ms":18446744073709551615)"), error_code::invalid_argument, "deadline_ms",
                    "at most");
    }
}

TEST_CASE("priority and deadline_ms are job fields: other ops refuse them", "[protocol][schedule]") {
    CHECK_ERROR(decode(R"({"op":"health","priority":"high"})"), error_code::invalid_argument, "priority", "no job");
    CHECK_ERROR(decode(R"({"op":"info","deadline_ms":5})"), error_code::invalid_argument, "deadline_ms", "no job");
}
