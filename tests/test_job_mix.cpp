// fflight bench's mixed jobs (job_mix), its report split by class, its text without rates when
// nothing was measured, and its live progress line: pure logic without a server; then one short
// mixed run against fflightd whose classes add up to the run.
#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "bench_progress.hpp"
#include "bench_report.hpp"
#include "client_test_support.hpp"
#include "command_line.hpp"
#include "job_mix.hpp"

using client::job_mix;
using client::parse_weighted_sizes;
using client::usage_error;
using client::weighted_size;

namespace {

// What `print` writes on standard output (fd 1, through a temporary file).
std::string stdout_of(const std::function<void()>& print) {
    temp_dir dir("fflight_job_mix");
    const std::string path = dir.file("stdout.txt");
    std::fflush(stdout);
    const int saved = ::dup(1);
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    REQUIRE(saved >= 0);
    REQUIRE(fd >= 0);
    ::dup2(fd, 1);
    ::close(fd);
    print();
    std::fflush(stdout);
    ::dup2(saved, 1);
    ::close(saved);
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

// How often each class is drawn for ids [0, n).
std::vector<std::uint64_t> draws(const job_mix& mix, std::uint64_t n) {
    std::vector<std::uint64_t> count(mix.classes().size());
    for (std::uint64_t id = 0; id < n; ++id) ++count.at(mix.class_of(id));
    return count;
}

}  // namespace

// ---- the lists of sizes ----------------------------------------------------------------------

TEST_CASE("job mix: a plain number is one size; sizes with weights are normalized", "[client][job_mix]") {
    const auto one = parse_weighted_sizes("1000", "--vertices", 1);
    REQUIRE(one.size() == 1);
    CHECK(one[0].value == 1000);
    CHECK(one[0].weight == 1.0);

    const auto two = parse_weighted_sizes("1000:0.9,1000000:0.1", "--vertices", 1);
    REQUIRE(two.size() == 2);
    CHECK(two[0].value == 1000);
    CHECK(two[1].value == 1000000);
    CHECK(two[0].weight == Approx(0.9 / (0.9 + 0.1)));
    CHECK(two[1].weight == Approx(0.1 / (0.9 + 0.1)));

    // Weights that do not add up to 1, one left out (it weighs 1), and the suffixes of --vertices N.
    const auto three = parse_weighted_sizes("64k:3,1M,7:4", "--vertices", 1);
    REQUIRE(three.size() == 3);
    CHECK(three[0].value == 64 * 1024);
    CHECK(three[1].value == 1024 * 1024);
    CHECK(three[2].value == 7);
    const double total = 3 + 1 + 4;
    CHECK(three[0].weight == Approx(3 / total));
    CHECK(three[1].weight == Approx(1 / total));
    CHECK(three[2].weight == Approx(4 / total));

    // --lights may be 0 (no light but the ambient), as a plain --lights 0 always could.
    CHECK(parse_weighted_sizes("0:1,8:1", "--lights", 0)[0].value == 0);
    CHECK(client::to_string(two) == "1000:0.9,1000000:0.1");
    CHECK(client::to_string(one) == "1000");
}

TEST_CASE("job mix: bad syntax, zero or negative sizes and weights, duplicates refused naming the option",
          "[client][job_mix]") {
    for (const std::string bad : {"",           ",",        "1000,", "1000:",     ":0.5",       "abc",        "1000:x",
                                  "1000:0.5:2", "1.5",      "0",     "0:1,10:1",  "-5",         "10:-1,20:1", "1000:0",
                                  "1000:inf",   "1000:nan", "10,10", "10:1,10:2", "10:1, 20:1", "1000: 1"}) {
        INFO("'" << bad << "'");
        try {
            parse_weighted_sizes(bad, "--vertices", 1);
            FAIL("accepted");
        } catch (const usage_error& e) {
            const std::string what = e.what();
            INFO(what);
            CHECK(contains(what, "--vertices"));
            CHECK(contains(what, "'" + bad + "'"));
        }
    }
    CHECK_THROWS_WITH(parse_weighted_sizes("10,10", "--lights", 0),
                      Catch::Contains("--lights") && Catch::Contains("given twice"));
    CHECK_THROWS_WITH(parse_weighted_sizes("-3", "--lights", 0), Catch::Contains("negative"));
    CHECK_THROWS_WITH(parse_weighted_sizes("100:0", "--lights", 0), Catch::Contains("over zero"));
}

// ---- the draw ----------------------------------------------------------------------------------

TEST_CASE("job mix: each class drawn in its share, within 5 standard deviations, the same for the same seed",
          "[client][job_mix]") {
    const auto vertices = parse_weighted_sizes("1000:0.9,1000000:0.1", "--vertices", 1);
    const auto lights = parse_weighted_sizes("1:1,8:3", "--lights", 0);
    const job_mix mix(vertices, lights, 7);
    REQUIRE(mix.classes().size() == 4);
    CHECK(mix.mixed());
    CHECK(mix.max_vertices() == 1000000);
    CHECK(mix.max_lights() == 8);
    double sum = 0;
    for (std::size_t v = 0; v < 2; ++v)
        for (std::size_t l = 0; l < 2; ++l) {
            const auto& c = mix.classes()[2 * v + l];
            CHECK(c.vertices == vertices[v].value);
            CHECK(c.lights == lights[l].value);
            CHECK(c.weight == Approx(vertices[v].weight * lights[l].weight));
            sum += c.weight;
        }
    CHECK(sum == Approx(1.0));

    const std::uint64_t n = 200000;
    const auto count = draws(mix, n);
    for (std::size_t k = 0; k < count.size(); ++k) {
        const double p = mix.classes()[k].weight;
        const double expected = static_cast<double>(n) * p, sigma = std::sqrt(static_cast<double>(n) * p * (1 - p));
        INFO("class " << k << ": " << count[k] << " draws, expected " << expected << " +- " << sigma);
        CHECK(std::abs(static_cast<double>(count[k]) - expected) < 5 * sigma);
    }
    // A function of the seed and the id: the same mix again, another seed another sequence.
    const job_mix again(vertices, lights, 7), other(vertices, lights, 8);
    std::size_t same = 0, differs = 0;
    for (std::uint64_t id = 0; id < 1000; ++id) {
        same += again.class_of(id) == mix.class_of(id);
        differs += other.class_of(id) != mix.class_of(id);
    }
    CHECK(same == 1000);
    CHECK(differs > 100);
}

TEST_CASE("job mix: one size of each is one class, every job in it", "[client][job_mix]") {
    const job_mix mix(parse_weighted_sizes("500", "--vertices", 1), parse_weighted_sizes("3", "--lights", 0), 1);
    REQUIRE(mix.classes().size() == 1);
    CHECK_FALSE(mix.mixed());
    CHECK(mix.classes()[0].vertices == 500);
    CHECK(mix.classes()[0].lights == 3);
    CHECK(mix.classes()[0].weight == 1.0);
    CHECK(draws(mix, 1000)[0] == 1000);
}

// ---- the report split by class -----------------------------------------------------------------

namespace {

// A report of a mixed run without a server: `jobs[k]` ok jobs of class k at latencies of
// (k + 1) ms, and one busy error in class 1 (of two or more).
client::bench_report mixed_report(const std::vector<std::uint64_t>& jobs, double seconds) {
    client::bench_report r;
    r.settings.servers = {client::server_address{"127.0.0.1", 7878}};
    r.encoding = "binary";
    r.format = "float32";
    const job_mix mix(parse_weighted_sizes("100:3,2000:1", "--vertices", 1), parse_weighted_sizes("2", "--lights", 0));
    r.classes = mix.classes();
    r.vertices = mix.max_vertices();
    r.lights = mix.max_lights();
    r.t.classes.resize(jobs.size());
    for (std::size_t k = 0; k < jobs.size(); ++k)
        for (std::uint64_t j = 0; j < jobs[k]; ++j) {
            const std::uint64_t ns = (k + 1) * 1000000;
            r.t.classes[k].corrected.record(ns);
            r.t.corrected.record(ns);
            r.t.uncorrected.record(ns);
            ++r.t.classes[k].jobs;
            ++r.t.jobs;
        }
    if (jobs.size() > 1) {
        r.t.classes[1].errors["busy"] = 1;
        r.t.errors["busy"] = 1;
    }
    r.t.bytes_out = 123456;
    r.t.bytes_in = 65432;
    r.seconds = seconds;
    return r;
}

}  // namespace

TEST_CASE("bench report: split by class, the classes' jobs adding up to the run's", "[client][job_mix]") {
    const std::vector<std::uint64_t> jobs = {300, 100};
    const double seconds = 2;
    const client::bench_report r = mixed_report(jobs, seconds);
    const bench_summary s = r.summary();
    REQUIRE(s.classes.size() == 2);
    std::uint64_t total = 0;
    double vertices = 0, vertex_lights = 0;
    for (std::size_t k = 0; k < 2; ++k) {
        const auto& c = s.classes[k];
        INFO("class " << k);
        CHECK(c.vertices == r.classes[k].vertices);
        CHECK(c.lights == r.classes[k].lights);
        CHECK(c.weight == Approx(r.classes[k].weight));
        CHECK(c.jobs == jobs[k]);
        CHECK(c.jobs_per_s == Approx(static_cast<double>(jobs[k]) / seconds));
        // Latency within the histogram's precision (1/128) of (k + 1) ms.
        CHECK(c.p50_ms == Approx(static_cast<double>(k + 1)).epsilon(1.0 / 128));
        CHECK(c.p99_ms == Approx(static_cast<double>(k + 1)).epsilon(1.0 / 128));
        CHECK(c.max_ms == Approx(static_cast<double>(k + 1)).epsilon(1.0 / 128));
        total += c.jobs;
        vertices += static_cast<double>(c.jobs * c.vertices);
        vertex_lights += static_cast<double>(c.jobs * c.vertices * c.lights);
    }
    CHECK(s.classes[0].errors.empty());
    CHECK(s.classes[1].errors == std::map<std::string, std::uint64_t>{{"busy", 1}});
    CHECK(total == s.jobs);
    // The run's vertex rate from the jobs of each class, not from the largest class's size.
    CHECK(s.vertices_per_s == Approx(vertices / seconds));
    CHECK(s.vertex_lights_per_s == Approx(vertex_lights / seconds));

    const nlohmann::json j = nlohmann::json::parse(encode_bench_report(s));
    REQUIRE(j.at("classes").size() == 2);
    CHECK(j.at("classes").at(1).at("jobs").get<std::uint64_t>() == jobs[1]);
    CHECK(j.at("classes").at(1).at("vertices").get<std::uint64_t>() == r.classes[1].vertices);
    CHECK(j.at("classes").at(1).at("errors").at("busy") == 1);

    const std::string text = stdout_of([&] { r.print_text(); });
    INFO(text);
    CHECK(contains(text, "mixed jobs: 2 classes"));
    CHECK(contains(text, "by class"));
    for (std::size_t k = 0; k < 2; ++k) {
        const std::string head = std::to_string(r.classes[k].vertices) + " x " + std::to_string(r.classes[k].lights);
        CHECK(contains(text, "    " + head + " "));
        CHECK(contains(text, ": " + std::to_string(jobs[k]) + " jobs, "));
    }
}

TEST_CASE("bench report: no class split without a mix, its one class all the jobs", "[client][job_mix]") {
    client::bench_report r = mixed_report({40}, 1);
    r.classes.clear();
    r.vertices = 300;
    r.lights = 2;
    const bench_summary s = r.summary();
    REQUIRE(s.classes.size() == 1);
    CHECK(s.classes[0].vertices == 300);
    CHECK(s.classes[0].jobs == s.jobs);
    CHECK(s.vertices_per_s == Approx(40.0 * 300));
    const std::string text = stdout_of([&] { r.print_text(); });
    CHECK(contains(text, "300 vertices x 2 lights"));
    CHECK_FALSE(contains(text, "by class"));
}

TEST_CASE("bench report: a run with no answer in its measured time prints no wire or job rate",
          "[client][job_mix][nothing_measured]") {
    // Bytes were sent, nothing answered: no measured time to divide them by.
    client::bench_report r = mixed_report({0, 0}, 0);
    r.classes.clear();
    r.t.classes.resize(1);
    const std::string text = stdout_of([&] { r.print_text(); });
    INFO(text);
    CHECK_FALSE(contains(text, "MB/s"));
    CHECK_FALSE(contains(text, "jobs/s"));
    CHECK(contains(text, "nothing measured"));
    const bench_summary s = r.summary();
    CHECK(std::isnan(s.mb_per_s_out));  // null in --json
    CHECK(s.jobs_per_s == 0);
    const nlohmann::json j = nlohmann::json::parse(encode_bench_report(s));
    CHECK(j.at("mb_per_s_out").is_null());
}

// ---- the live progress line --------------------------------------------------------------------

TEST_CASE("bench progress: elapsed and total, jobs, current rate, p99 so far, errors", "[client][job_mix]") {
    client::bench_progress p;
    p.elapsed_s = 3.25;
    p.total_s = 11;
    p.jobs = 1234;
    p.rate = 401.6;
    p.p99_ms = 1.2345;
    p.errors = 2;
    CHECK(client::format_progress(p) == "[  3.2/11.0 s] 1234 jobs, 402 jobs/s, p99 1.234 ms, 2 errors");
    p.errors = 1;
    p.warming = true;
    CHECK(client::format_progress(p) == "[  3.2/11.0 s] warming up, 1234 jobs, 402 jobs/s, p99 1.234 ms, 1 error");
    // By a count: no total time, the jobs out of --requests; before the first job no p99.
    client::bench_progress q;
    q.elapsed_s = 0.5;
    q.requests = 5000;
    q.p99_ms = 0;
    CHECK(client::format_progress(q) == "[  0.5 s] 0/5000 jobs, 0 jobs/s, p99 -, 0 errors");
    // One line: no newline or carriage return of its own (the caller redraws it with "\r").
    CHECK(client::format_progress(p).find_first_of("\r\n") == std::string::npos);
}

// ---- end to end --------------------------------------------------------------------------------

TEST_CASE("fflight bench --vertices and --lights lists: classes adding up to the run, the limits of the largest",
          "[client][job_mix][bench_mix]") {
    const std::uint64_t max_vertices = 1000, max_lights = 4;
    server_process s = server_process::start(
        {"--max-vertices", std::to_string(max_vertices), "--max-lights", std::to_string(max_lights)});
    const std::string server = s.address().to_string();
    const std::string vertices = "100:0.7,300:0.3", lights = "1:1,3:1";
    const std::uint64_t requests = 200, seed = 5;
    const run_result r = run_fflight({"bench", "--server", server, "--vertices", vertices, "--lights", lights,
                                      "--requests", std::to_string(requests), "--warmup", "0", "--concurrency", "2",
                                      "--seed", std::to_string(seed), "--timeout", "10", "--json"});
    const json report = bench_json(r);
    check_healthy_bench(report);
    INFO(report.dump(2));
    // Piped: no live line on stderr.
    CHECK(r.err.find('\r') == std::string::npos);
    CHECK_FALSE(contains(r.err, "\033[K"));

    // Jobs 0..199 measured, each of the class its id draws.
    const job_mix mix(parse_weighted_sizes(vertices, "--vertices", 1), parse_weighted_sizes(lights, "--lights", 0),
                      seed);
    const auto expected = draws(mix, requests);
    const json& classes = report.at("classes");
    REQUIRE(classes.size() == mix.classes().size());
    std::uint64_t total = 0;
    for (std::size_t k = 0; k < classes.size(); ++k) {
        INFO("class " << k);
        CHECK(classes[k].at("vertices").get<std::uint64_t>() == mix.classes()[k].vertices);
        CHECK(classes[k].at("lights").get<std::uint64_t>() == mix.classes()[k].lights);
        CHECK(classes[k].at("weight").get<double>() == Approx(mix.classes()[k].weight));
        CHECK(classes[k].at("jobs").get<std::uint64_t>() == expected[k]);
        CHECK(classes[k].at("errors").empty());
        total += classes[k].at("jobs").get<std::uint64_t>();
    }
    CHECK(total == report.at("jobs").get<std::uint64_t>());
    CHECK(total == requests);
    CHECK(report.at("vertices").get<std::uint64_t>() == mix.max_vertices());
    CHECK(report.at("seed").get<std::uint64_t>() == seed);

    // The text report: a line per class.
    const run_result text = run_fflight({"bench", "--server", server, "--vertices", vertices, "--lights", lights,
                                         "--requests", "20", "--warmup", "0", "--concurrency", "1", "--no-progress"});
    INFO(text);
    CHECK(text.status == 0);
    CHECK(contains(text.out, "by class"));
    for (const auto& c : mix.classes())
        CHECK(contains(text.out, "    " + std::to_string(c.vertices) + " x " + std::to_string(c.lights) + " "));

    // A mix whose largest size is over the server's limit: refused before anything is sent, by its
    // option and the server's numbers.
    const double jobs_before = server_jobs(s);
    const std::string over = std::to_string(2 * max_vertices);
    const run_result big = run_fflight(
        {"bench", "--server", server, "--vertices", "100:0.99," + over + ":0.01", "--requests", "5", "--warmup", "0"});
    INFO(big);
    CHECK(big.status == 1);
    CHECK(contains(big.err, "--vertices " + over));
    CHECK(contains(big.err, server + "'s limit of " + std::to_string(max_vertices) + " vertices per job"));
    const run_result many = run_fflight({"bench", "--server", server, "--vertices", "100", "--lights",
                                         "1:0.5," + std::to_string(max_lights + 1) + ":0.5", "--requests", "5"});
    INFO(many);
    CHECK(many.status == 1);
    CHECK(contains(many.err, "--lights " + std::to_string(max_lights + 1)));
    CHECK(server_jobs(s) == jobs_before);
}

TEST_CASE("fflight bench: a list's refusals exit 2 naming the option; --seed is for the open loop or a mix",
          "[client][job_mix]") {
    // Usage errors, before any server is asked: none listens on the default address here.
    const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
        {{"--vertices", "1000:0.9,1000:0.1"}, "--vertices"},
        {{"--vertices", "0:1,10:1"}, "--vertices"},
        {{"--vertices", "100:-1,10:1"}, "--vertices"},
        {{"--vertices", "100;1"}, "--vertices"},
        {{"--lights", "1:0,2:1"}, "--lights"},
        {{"--lights", "-1:1"}, "--lights"},
        {{"--seed", "3"}, "--seed"}};
    for (const auto& [args, option] : cases) {
        std::vector<std::string> a = {"bench", "--server", "127.0.0.1:" + std::to_string(free_port())};
        a.insert(a.end(), args.begin(), args.end());
        const run_result r = run_fflight(a, 30s);
        INFO(r);
        CHECK(r.status == 2);
        CHECK(contains(r.err, option));
    }
}

TEST_CASE("fflight bench against a server that never answers in fflight's protocol prints no wire rate",
          "[client][job_mix][nothing_measured]") {
    http_400_listener not_fflight;
    const run_result r = run_fflight({"bench", "--server", not_fflight.address(), "--requests", "3", "--warmup", "0",
                                      "--concurrency", "1", "--timeout", "5"},
                                     60s);
    INFO(r);
    CHECK(r.status == 1);
    CHECK(contains(r.out, "nothing measured"));
    CHECK_FALSE(contains(r.out, "MB/s"));
}
