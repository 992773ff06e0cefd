// fflight verify against a real fflightd.
#include "client_test_support.hpp"

TEST_CASE("fflight verify passes against a real server", "[client]") {
    server_process s = server_process::start();
    const run_result r =
        run_fflight({"verify", "--server", s.address().to_string(), "--jobs", "5", "--vertices", "500"});
    INFO(r);
    CHECK(r.status == 0);
    CHECK(contains(r.out, "PASS"));
    CHECK_FALSE(contains(r.out, "FAIL"));
    CHECK(contains(r.out, "5 jobs"));
}

TEST_CASE("fflight verify: jobs refused by the server FAIL, saying by which code and why", "[client][verify_fail]") {
    temp_dir dir("fflight_client");
    const std::string token_file = dir.file("token");
    write_file(token_file, "verify-token-0123456789abcdef\n");
    server_process s = server_process::start({"--token-file", token_file});
    const std::uint64_t jobs = 3;
    const std::vector<std::string> args = {
        "verify", "--server", s.address().to_string(), "--jobs", std::to_string(jobs), "--vertices", "100"};
    SECTION("without the token, --quiet: the summary says every job was refused, and why") {
        auto quiet = args;
        quiet.push_back("--quiet");
        const run_result r = run_fflight(quiet);
        INFO(r);
        CHECK(r.status == 1);
        CHECK(contains(r.out, "FAIL"));
        CHECK_FALSE(contains(r.out, "PASS"));
        CHECK(contains(r.out, "0 checked"));
        // As bench says the server's errors: code, count, field and the server's message.
        CHECK(contains(r.out, std::to_string(jobs) + " refused (unauthorized " + std::to_string(jobs) +
                                  ": token: this server requires a token"));
        CHECK(contains(r.out, "no job checked"));
    }
    SECTION("with it: PASS, every job checked") {
        auto with = args;
        with.insert(with.end(), {"--token-file", token_file});
        const run_result r = run_fflight(with);
        INFO(r);
        CHECK(r.status == 0);
        CHECK(contains(r.out, std::to_string(jobs) + " checked"));
        CHECK(contains(r.out, "PASS"));
    }
}
