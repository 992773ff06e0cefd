// How fflightd reads a binary frame's sections: a scene of many small objects is read from the
// connection's buffer, not with one read a section (issue 16: 1,000 objects of 100 vertices were
// 3x slower end to end than one mesh of 100k, for their 2,000 reads).
#include <random>
#include <sstream>

#include "connection.hpp"
#include "fflight/random_scene.hpp"
#include "server_process.hpp"
#include "test_support.hpp"

using namespace fflight;
using namespace fflight::test;
using namespace std::chrono_literals;

namespace {

// The reads of the last "binary frame from ...: N sections, B bytes, read in K reads" line of
// `log` (fflightd --verbose), or -1.
long long frame_reads(const std::string& log, std::size_t& sections) {
    const std::string tail = " reads";
    const std::size_t at = log.rfind(" sections, ");
    if (at == std::string::npos) return -1;
    const std::size_t start = log.rfind(' ', at - 1) + 1;
    sections = std::stoull(log.substr(start, at - start));
    const std::size_t in = log.find("read in ", at);
    return in == std::string::npos ? -1 : std::stoll(log.substr(in + 8));
}

}  // namespace

TEST_CASE("a binary scene of many small objects is read without a read call a section", "[server][scenes]") {
    server_process s = server_process::start({"--device", "reference", "--verbose"});
    std::mt19937_64 rng(1606);
    random_scene_options o;
    o.vertices = 12000;
    const std::size_t objects = 600;
    const job j = random_scene_job(rng, o, objects);
    const binary_message m = encode_binary_request("1", j);
    // positions and normals an object, and colors for those that have them.
    const std::size_t sections = m.sections.size();
    REQUIRE(sections >= 2 * objects);

    client::connection c = s.connect();
    c.send(m, 60s);
    const response r = c.receive(120s);
    INFO(r.message);
    REQUIRE(r.ok);
    CHECK(r.objects.size() == objects);
    std::size_t logged_sections = 0;
    const long long reads = frame_reads(s.log(), logged_sections);
    INFO(s.log().substr(s.log().size() > 2000 ? s.log().size() - 2000 : 0));
    REQUIRE(reads >= 0);
    CHECK(logged_sections == sections);
    // One read a 64 KiB buffer (and what the socket had ready), not one a section.
    CHECK(reads < static_cast<long long>(sections / 4));
}
