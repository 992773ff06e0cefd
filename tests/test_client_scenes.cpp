// fflight verify and bench with scenes (--objects), against one real fflightd.
#include "client_test_support.hpp"

TEST_CASE("fflight verify --objects and bench --objects against a real server", "[client][scenes]") {
    server_process s = server_process::start();
    SECTION("verify: scenes of up to 12 objects, both encodings, checked object by object") {
        const run_result r = run_fflight(
            {"verify", "--server", s.address().to_string(), "--jobs", "6", "--vertices", "600", "--objects", "12"});
        INFO(r);
        CHECK(r.status == 0);
        CHECK(contains(r.out, "PASS"));
        CHECK_FALSE(contains(r.out, "FAIL"));
        CHECK(contains(r.out, "6 checked"));
        CHECK(contains(r.out, " objects, "));
    }
    for (const char* encoding : {"binary", "json"}) {
        SECTION(std::string("bench: a scene of 10 objects a job, ") + encoding) {
            const run_result r = run_fflight({"bench", "--server", s.address().to_string(), "--objects", "10",
                                              "--vertices", "2000", "--encoding", encoding, "--concurrency", "2",
                                              "--requests", "20", "--warmup-requests", "2", "--json"});
            INFO(r);
            CHECK(r.status == 0);
            CHECK(contains(r.out, "\"errors\""));
        }
    }
    SECTION("bench --objects over the limit is a usage error") {
        const run_result r = run_fflight({"bench", "--server", s.address().to_string(), "--objects", "9000"});
        CHECK(r.status == 2);
        CHECK(contains(r.err, "--objects"));
    }
}
