// Bugs that fuzzing or the sanitizers found, each kept as the test that
// would have caught it (the fuzz inputs themselves are replayed by the
// test_fuzz_* tests from tests/fuzz/crashes/). Run under scripts/sanitize.sh
// too, where undefined behaviour is fatal.
#include <chrono>
#include <string>
#include <vector>

#include "connection.hpp"
#include "fflight/binary_frame.hpp"
#include "fflight/job_codec.hpp"
#include "server_process.hpp"
#include "test_support.hpp"

using namespace fflight;
using namespace fflight::test;
using namespace std::chrono_literals;

namespace {
binary::section empty_section(binary::section_kind k) { return {k, binary::section_format::float32, 0}; }

// Sends a binary job of no vertices with these (empty) sections; its answer,
// checked to be a job of no vertices with the id `id`.
response empty_job(client::connection& c, std::vector<binary::section> sections, const char* envelope,
                   const std::string& id) {
    c.send(binary::encode_head(sections, envelope), 10s);
    response r = c.receive(30s);
    INFO(r.message);
    REQUIRE(r.ok);
    CHECK(r.id == id);
    REQUIRE(r.colors.has_value());
    CHECK(r.colors->vertex_count == 0);
    return r;
}
}  // namespace

// Found by fuzz_binary_request under UBSan: session::read_exact copied the
// buffered part of a section with memcpy even when it was empty, and a mesh
// of no vertices has no buffers, so it passed memcpy a null pointer
// (undefined behaviour, even for 0 bytes).
TEST_CASE("a binary job of no vertices is answered by a real server, with and without colors", "[server][regression]") {
    server_process s = server_process::start({"--device", "reference"});
    client::connection c = s.connect();

    empty_job(c, {empty_section(binary::section_kind::positions), empty_section(binary::section_kind::normals)},
              R"({"id":"empty","lights":[{}]})", "\"empty\"");
    const response with_colors =
        empty_job(c,
                  {empty_section(binary::section_kind::normals), empty_section(binary::section_kind::colors),
                   empty_section(binary::section_kind::positions)},
                  R"({"id":2,"color_material":{},"light_model":{"two_side":true}})", "2");
    CHECK(!with_colors.colors->back.empty());

    // The connection is still in step: a JSON job after them is answered.
    c.send(std::string(R"({"id":3,"mesh":{"positions":[0,0,0],"normals":[0,0,1]}})") + "\n", 10s);
    const response after = c.receive(30s);
    CHECK(after.ok);
    CHECK(after.id == "3");
}
