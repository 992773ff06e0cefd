// fflight's usage errors and refused arguments, and the server's limits asked before a job is built.
#include "client_test_support.hpp"

// ---- usage ------------------------------------------------------------------------------------

TEST_CASE("fflight usage errors exit 2 naming the culprit; --help exits 0", "[client]") {
    const run_result unknown = run_fflight({"frobnicate"});
    INFO(unknown);
    CHECK(unknown.status == 2);
    CHECK(contains(unknown.err, "frobnicate"));

    const run_result none = run_fflight({});
    CHECK(none.status == 2);
    CHECK(contains(none.err, "usage: fflight"));

    const run_result help = run_fflight({"--help"});
    CHECK(help.status == 0);
    CHECK(contains(help.out, "bench"));

    for (const std::string command : {"light", "verify", "bench", "health"}) {
        const run_result bad = run_fflight({command, "--frobnicate", "1"});
        INFO(bad);
        CHECK(bad.status == 2);
        CHECK(contains(bad.err, "--frobnicate"));

        const run_result missing = run_fflight({command, "--server"});
        INFO(missing);
        CHECK(missing.status == 2);
        CHECK(contains(missing.err, "--server"));

        const run_result h = run_fflight({command, "--help"});
        INFO(h);
        CHECK(h.status == 0);
        CHECK(contains(h.out, "usage: fflight " + command));
        CHECK(contains(h.out, "--server"));
    }

    const run_result number = run_fflight({"bench", "--duration", "soon"});
    INFO(number);
    CHECK(number.status == 2);
    CHECK(contains(number.err, "--duration"));

    const run_result both = run_fflight({"bench", "--rate", "10", "--concurrency", "2"});
    INFO(both);
    CHECK(both.status == 2);
    CHECK(contains(both.err, "--rate"));
}

TEST_CASE("fflight bench and verify refuse zero, negative and conflicting arguments, naming them",
          "[client][usage_args]") {
    // Nothing listens at `nowhere`: an argument that slipped through would end in a connection error (exit 1).
    const std::string nowhere = "127.0.0.1:" + std::to_string(free_port());
    struct refusal {
        std::vector<std::string> args;
        std::vector<std::string> named;  // what the message must name
    };
    const std::vector<refusal> refusals = {
        {{"bench", "--duration", "0"}, {"--duration"}},
        {{"bench", "--duration", "-1"}, {"--duration"}},
        {{"bench", "--warmup", "-1"}, {"--warmup"}},
        {{"bench", "--requests", "0"}, {"--requests"}},
        {{"bench", "--requests", "-5"}, {"--requests"}},
        {{"bench", "--rate", "0"}, {"--rate"}},
        {{"bench", "--rate", "-10"}, {"--rate"}},
        {{"bench", "--rate", "inf"}, {"--rate"}},
        {{"bench", "--rate", "nan"}, {"--rate"}},
        {{"bench", "--concurrency", "0"}, {"--concurrency"}},
        {{"bench", "--rate", "10", "--connections", "0"}, {"--connections"}},
        {{"bench", "--vertices", "0"}, {"--vertices"}},
        {{"bench", "--timeout", "0"}, {"--timeout"}},
        {{"bench", "--warmup-requests", "-1"}, {"--warmup-requests"}},
        {{"bench", "--requests", "10", "--duration", "2"}, {"--requests", "--duration"}},
        {{"bench", "--warmup", "1", "--warmup-requests", "10"}, {"--warmup", "--warmup-requests"}},
        {{"bench", "--rate", "10", "--concurrency", "2"}, {"--rate", "--concurrency"}},
        {{"bench", "--connections", "4"}, {"--connections", "--concurrency"}},
        {{"bench", "--max-p99", "0"}, {"--max-p99"}},
        {{"bench", "--max-p99", "-1"}, {"--max-p99"}},
        {{"bench", "--max-p99", "soon"}, {"--max-p99"}},
        {{"bench", "--max-latency", "0:5"}, {"--max-latency"}},
        {{"bench", "--max-latency", "100.5:5"}, {"--max-latency"}},
        {{"bench", "--max-latency", "50:0"}, {"--max-latency"}},
        {{"bench", "--max-latency", "50"}, {"--max-latency"}},
        {{"bench", "--max-latency", "99:10,"}, {"--max-latency"}},
        {{"bench", "--max-error-rate", "1.5"}, {"--max-error-rate"}},
        {{"bench", "--max-error-rate", "-0.1"}, {"--max-error-rate"}},
        {{"bench", "--rate", "10", "--arrival", "uniform"}, {"--arrival"}},
        {{"bench", "--arrival", "poisson"}, {"--arrival", "--rate"}},
        {{"bench", "--seed", "3"}, {"--seed", "--rate"}},
        {{"bench", "--interval", "0"}, {"--interval"}},
        {{"bench", "--interval", "-1"}, {"--interval"}},
        {{"bench", "--rate", "10", "--arrival", "poisson", "--seed", "-1"}, {"--seed"}},
        {{"verify", "--jobs", "0"}, {"--jobs"}},
        {{"verify", "--vertices", "0"}, {"--vertices"}},
        {{"verify", "--timeout", "0"}, {"--timeout"}},
    };
    for (const auto& [args, named] : refusals) {
        std::vector<std::string> a = args;
        a.insert(a.end(), {"--server", nowhere});
        const run_result r = run_fflight(a, 30s);
        INFO(r);
        CHECK(r.status == 2);
        CHECK(r.out.empty());
        for (const auto& option : named) CHECK(contains(r.err, option));
    }
}

// ---- the server's limits, asked before a job is built ------------------------------------------

TEST_CASE("fflight bench, verify and light refuse a job over the server's info limits, with its numbers",
          "[client][limits]") {
    const std::uint64_t max_vertices = 1000, max_lights = 4;
    server_process s = server_process::start(
        {"--max-vertices", std::to_string(max_vertices), "--max-lights", std::to_string(max_lights)});
    const std::string server = s.address().to_string();
    const std::string over = std::to_string(2 * max_vertices);
    const auto check_refused = [&](const run_result& r, const std::vector<std::string>& parts) {
        INFO(r);
        CHECK_FALSE(r.timed_out);
        CHECK(r.status == 1);
        for (const auto& part : parts) CHECK(contains(r.err, part));
        CHECK(server_jobs(s) == 0);  // nothing was sent
    };
    const std::string vertex_limit = server + "'s limit of " + std::to_string(max_vertices) + " vertices per job";
    SECTION("bench --vertices") {
        check_refused(run_fflight({"bench", "--server", server, "--vertices", over, "--requests", "5", "--json"}, 60s),
                      {"--vertices " + over, vertex_limit, "info: max_vertices"});
    }
    SECTION("bench over two servers: the smallest limit of all, named by its server") {
        server_process roomy = server_process::start({"--max-vertices", std::to_string(10 * max_vertices)});
        check_refused(run_fflight({"bench", "--server", roomy.address().to_string() + "," + server, "--vertices", over,
                                   "--requests", "5"},
                                  60s),
                      {"--vertices " + over, vertex_limit});
        CHECK(server_jobs(roomy) == 0);
    }
    SECTION("bench --lights") {
        const std::string lights = std::to_string(max_lights + 1);
        check_refused(run_fflight({"bench", "--server", server, "--vertices", "100", "--lights", lights}, 60s),
                      {"--lights " + lights, server + "'s limit of " + std::to_string(max_lights) + " lights per job",
                       "info: max_lights"});
    }
    SECTION("bench --encoding json: the built request's size over the message limit") {
        // Within the vertex limit, and over the least bytes a request of that many vertices takes: only
        // the built request's size tells; a server whose limit is one byte short of it.
        const std::uint64_t vertices = max_vertices;
        const std::uint64_t bytes = client::request_template::make(benchmark_job(vertices, 8), false, "").bytes;
        server_process tight = server_process::start({"--max-message-bytes", std::to_string(bytes - 1)});
        const run_result r = run_fflight({"bench", "--server", tight.address().to_string(), "--vertices",
                                          std::to_string(vertices), "--encoding", "json", "--requests", "5"},
                                         60s);
        INFO(r);
        CHECK(r.status == 1);
        CHECK(contains(r.err, std::to_string(bytes) + " bytes a request, json"));
        CHECK(contains(r.err, tight.address().to_string() + "'s limit of " + std::to_string(bytes - 1) +
                                  " bytes per message (info: max_message_bytes)"));
        CHECK(server_jobs(tight) == 0);
    }
    SECTION("bench: a request clearly over the message limit is refused, estimated, before it is built") {
        server_process tight = server_process::start({"--max-message-bytes", "1M"});
        const std::uint64_t vertices = std::uint64_t{1} << 20;  // over 24 MiB in either encoding
        for (const std::string encoding : {"json", "binary"}) {
            const run_result r = run_fflight({"bench", "--server", tight.address().to_string(), "--vertices",
                                              std::to_string(vertices), "--encoding", encoding, "--requests", "5"},
                                             60s);
            INFO(r);
            CHECK(r.status == 1);
            CHECK(contains(r.err, "--vertices " + std::to_string(vertices) + " (about "));
            CHECK(contains(r.err, "bytes a request, " + encoding + ", estimated"));
            CHECK(contains(r.err, tight.address().to_string() + "'s limit of " + std::to_string(1 << 20) +
                                      " bytes per message (info: max_message_bytes)"));
        }
        CHECK(server_jobs(tight) == 0);
    }
    SECTION("verify --vertices") {
        check_refused(run_fflight({"verify", "--server", server, "--vertices", over, "--jobs", "2"}, 60s),
                      {"--vertices " + over, vertex_limit, "info: max_vertices"});
    }
    SECTION("verify keeps its random scenes within the server's lights") {
        const run_result r = run_fflight({"verify", "--server", server, "--vertices", "100", "--jobs", "12"}, 60s);
        INFO(r);
        CHECK(r.status == 0);
        CHECK(contains(r.out, "PASS"));
        std::istringstream lines(r.out);
        std::size_t jobs = 0;
        for (std::string line; std::getline(lines, line);) {
            const auto at = line.find(" lights");
            if (line.rfind("job ", 0) != 0 || at == std::string::npos) continue;
            const auto start = line.rfind(' ', at - 1) + 1;
            CHECK(std::stoull(line.substr(start, at - start)) <= max_lights);
            ++jobs;
        }
        CHECK(jobs == 12);
    }
    SECTION("light: the mesh file's vertices") {
        temp_dir dir("fflight_client");
        // A grid of (n+1)^2 vertices, over the limit.
        const int n = 40;
        std::string obj;
        for (int y = 0; y <= n; ++y)
            for (int x = 0; x <= n; ++x) obj += "v " + std::to_string(x) + " " + std::to_string(y) + " 0\n";
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                const int a = y * (n + 1) + x + 1, b = a + 1, c = a + n + 1, d = c + 1;
                obj += "f " + std::to_string(a) + " " + std::to_string(b) + " " + std::to_string(d) + "\nf " +
                       std::to_string(a) + " " + std::to_string(d) + " " + std::to_string(c) + "\n";
            }
        write_file(dir.file("grid.obj"), obj);
        const std::size_t vertices = client::load_mesh(dir.file("grid.obj")).vertex_count();
        REQUIRE(vertices > max_vertices);
        check_refused(
            run_fflight({"light", dir.file("grid.obj"), "--server", server, "-o", dir.file("grid.ply")}, 60s),
            {dir.file("grid.obj") + " (" + std::to_string(vertices) + " vertices)", vertex_limit, "--chunk-vertices"});
        CHECK_FALSE(fs::exists(dir.file("grid.ply")));
    }
    SECTION("light: the scene file's lights") {
        temp_dir dir("fflight_client");
        std::string lights;
        for (std::uint64_t k = 0; k <= max_lights; ++k) lights += std::string(k ? "," : "") + "{}";
        write_file(dir.file("many.json"), R"({"lights": [)" + lights + "]}");
        write_file(dir.file("cube.obj"), cube_obj());
        check_refused(run_fflight({"light", dir.file("cube.obj"), "--scene", dir.file("many.json"), "--server", server,
                                   "-o", dir.file("many.ply")},
                                  60s),
                      {dir.file("many.json") + " (" + std::to_string(max_lights + 1) + " lights)",
                       server + "'s limit of " + std::to_string(max_lights) + " lights per job"});
    }
}
