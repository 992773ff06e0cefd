// fflight bench --rate-sweep (rate_sweep.hpp): the plan parsed and refused, steps judged from
// tallies made up for them, the knee and the exit status of synthetic sweeps, the table and the
// JSON report; then one short sweep of fflight against a server slowed on purpose. Linked into
// test_client.
#include <sys/wait.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include <png.h>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "plot.hpp"
#include "rate_sweep.hpp"
#include "server_process.hpp"
#include "test_support.hpp"

using namespace fflight;
using namespace fflight::client;
using json = nlohmann::json;

namespace {

// A tally of `jobs` ok jobs sent on time, latencies 1, 2, ... ms (cycling through 1..100).
tally healthy(std::uint64_t jobs) {
    tally t;
    t.jobs = jobs;
    t.sent = jobs;
    for (std::uint64_t i = 0; i < jobs; ++i) t.corrected.record((i % 100 + 1) * 1000000);
    return t;
}

sweep_step step(double rate, bool passed, std::uint64_t jobs = 100) {
    sweep_step s;
    s.offered = rate;
    s.achieved = rate;
    s.jobs = jobs;
    s.verdict.exit_status = passed ? 0 : bench_verdict::threshold_failed;
    if (!passed) s.verdict.reasons.push_back("made up to fail");
    return s;
}

std::vector<sweep_step> steps(const std::vector<bool>& passed) {
    std::vector<sweep_step> out;
    for (std::size_t i = 0; i < passed.size(); ++i) out.push_back(step(100.0 * static_cast<double>(i + 1), passed[i]));
    return out;
}

sweep_plan plan(double from, double to, double by) {
    sweep_plan p = parse_rate_sweep(std::to_string(from) + ":" + std::to_string(to) + ":" + std::to_string(by));
    p.step_seconds = 1;
    return p;
}

bool any_contains(const std::vector<std::string>& lines, const std::string& part) {
    for (const auto& l : lines)
        if (l.find(part) != std::string::npos) return true;
    return false;
}

bench_report base_report() {
    bench_report b;
    b.settings.servers = {server_address::parse("127.0.0.1:7878")};
    b.settings.open_loop = true;
    b.settings.connections = 4;
    b.encoding = "binary";
    b.format = "float32";
    b.vertices = 1000;
    b.lights = 8;
    return b;
}

}  // namespace

TEST_CASE("rate sweep: FROM:TO:STEP gives FROM, FROM+STEP, ... up to TO; bad values refused", "[client][rate_sweep]") {
    const sweep_plan p = parse_rate_sweep("100:1000:100");
    CHECK(p.from == 100);
    CHECK(p.to == 1000);
    CHECK(p.step == 100);
    const auto rates = p.rates();
    REQUIRE(rates.size() == 10);
    for (std::size_t k = 0; k < rates.size(); ++k) CHECK(rates[k] == 100.0 * static_cast<double>(k + 1));
    CHECK(parse_rate_sweep("0.1:0.3:0.1").rates().size() == 3);  // the last step on TO despite rounding
    CHECK(parse_rate_sweep("50:120:50").rates() == std::vector<double>{50, 100});
    CHECK(parse_rate_sweep("7:7:1").rates() == std::vector<double>{7});
    CHECK(parse_rate_sweep("1:100:1").rates().size() == sweep_plan::max_steps);

    for (const auto& [bad, why] : std::vector<std::pair<std::string, std::string>>{{"0:10:1", "FROM is not over zero"},
                                                                                   {"-5:10:1", "FROM is not over zero"},
                                                                                   {"1:10:0", "STEP is not over zero"},
                                                                                   {"1:10:-2", "STEP is not over zero"},
                                                                                   {"10:5:1", "TO is below FROM"},
                                                                                   {"1:101:1", "over 100 steps"},
                                                                                   {"1:10", "is not FROM:TO:STEP"},
                                                                                   {"1:10:1:2", "is not FROM:TO:STEP"},
                                                                                   {"a:10:1", "is not FROM:TO:STEP"},
                                                                                   {"1::1", "is not FROM:TO:STEP"},
                                                                                   {"1:10:inf", "is not FROM:TO:STEP"},
                                                                                   {"", "is not FROM:TO:STEP"}}) {
        INFO("'" << bad << "'");
        CHECK_THROWS_AS(parse_rate_sweep(bad), usage_error);
        CHECK_THROWS_WITH(parse_rate_sweep(bad),
                          Catch::Contains("--rate-sweep: '" + bad + "'") && Catch::Contains(why));
    }
}

TEST_CASE("rate sweep: a step passes on its thresholds, no error, on time and at its rate", "[client][rate_sweep]") {
    const threshold p99{threshold::kind::latency, 99, 0, "--max-p99"};
    const tally ok = healthy(1000);
    const double measured_p99 = static_cast<double>(ok.corrected.percentile(99)) / 1e6;

    const sweep_step s = judge_step(1000, ok, 1.0, 1.0, {});
    CHECK(s.passed());
    CHECK(s.kept_up);
    CHECK(s.offered == 1000);
    CHECK(s.achieved == 1000);
    CHECK(s.p99_ms == measured_p99);
    CHECK(s.p50_ms == static_cast<double>(ok.corrected.percentile(50)) / 1e6);
    CHECK(s.max_ms == static_cast<double>(ok.corrected.max()) / 1e6);

    // The thresholds: the run's own, judged the same (bench_verdict).
    threshold over = p99, under = p99;
    over.limit = measured_p99;
    under.limit = measured_p99 * 0.9;
    CHECK(judge_step(1000, ok, 1.0, 1.0, {over}).passed());
    const sweep_step slow = judge_step(1000, ok, 1.0, 1.0, {under});
    CHECK_FALSE(slow.passed());
    CHECK(slow.verdict.exit_status == bench_verdict::threshold_failed);
    CHECK(any_contains(slow.verdict.reasons, "--max-p99"));

    // No threshold: an error fails the step, unless --max-error-rate tolerates it.
    tally errors = ok;
    errors.errors["busy"] = 1;
    CHECK_FALSE(judge_step(1000, errors, 1.0, 1.0, {}).passed());
    CHECK(judge_step(1000, errors, 1.0, 1.0, {{threshold::kind::error_rate, 0, 0.01, "--max-error-rate"}}).passed());

    // Fallen behind: over 1% of the jobs sent late.
    tally behind = ok;
    behind.sent_late = 11;
    const sweep_step late = judge_step(1000, behind, 1.0, 1.0, {});
    CHECK_FALSE(late.passed());
    CHECK(late.late == 11);

    // The rate not kept: 1000 jobs sent in the step's second, answered over 1.25 s (800 jobs/s).
    const sweep_step queued = judge_step(1000, ok, 1.25, 1.0, {over});
    CHECK_FALSE(queued.passed());
    CHECK_FALSE(queued.kept_up);
    CHECK(queued.achieved == Approx(800));
    CHECK(queued.verdict.exit_status == bench_verdict::run_failed);
    CHECK(any_contains(queued.verdict.reasons, "did not keep the rate: answered 800 jobs/s, under 90% of the 1000"));
    // Kept at 90% of the rate (909 jobs/s), not under it (893); errors are answers too (judged as
    // errors).
    CHECK(judge_step(1000, ok, 1.1, 1.0, {}).kept_up);
    CHECK_FALSE(judge_step(1000, ok, 1.12, 1.0, {}).kept_up);
    // Over the step's length at least: the last answers come a latency after its end.
    CHECK(judge_step(1000, ok, 0.9, 1.0, {}).achieved == 1000);
    tally half_busy = healthy(500);
    half_busy.sent = 1000;
    half_busy.errors["busy"] = 500;
    const sweep_step busy = judge_step(1000, half_busy, 1.0, 1.0, {});
    CHECK(busy.kept_up);
    CHECK_FALSE(busy.passed());
    CHECK(busy.errors == 500);
}

TEST_CASE("rate sweep: the knee is the last of the passing steps the sweep starts with", "[client][rate_sweep]") {
    CHECK(find_knee(steps({true, true, false})) == std::optional<std::size_t>(1));
    CHECK(find_knee(steps({true, true, true})) == std::optional<std::size_t>(2));
    CHECK(find_knee(steps({true, false, true})) == std::optional<std::size_t>(0));  // a pass above a failure is noise
    CHECK_FALSE(find_knee(steps({false})).has_value());
    CHECK_FALSE(find_knee(steps({false, true})).has_value());
    CHECK_FALSE(find_knee({}).has_value());

    // Exit status: 0 with a knee, 3 when the first step failed, 1 when it measured nothing.
    CHECK(sweep_exit_status(steps({true, false}), 0) == 0);
    CHECK(sweep_exit_status(steps({false}), std::nullopt) == bench_verdict::threshold_failed);
    std::vector<sweep_step> nothing = {step(100, false, 0)};
    CHECK(sweep_exit_status(nothing, std::nullopt) == bench_verdict::run_failed);
    CHECK(sweep_exit_status({}, std::nullopt) == bench_verdict::run_failed);

    const sweep_result stopped = conclude_sweep(plan(100, 500, 100), steps({true, true, false}));
    CHECK(stopped.knee == std::optional<std::size_t>(1));
    CHECK(stopped.stopped_early);
    CHECK(stopped.exit_status == 0);
    CHECK(stopped.reasons.empty());
    const sweep_result all = conclude_sweep(plan(100, 300, 100), steps({true, true, true}));
    CHECK(all.knee == std::optional<std::size_t>(2));
    CHECK_FALSE(all.stopped_early);
    const sweep_result first_failed = conclude_sweep(plan(100, 300, 100), steps({false}));
    CHECK(first_failed.exit_status == bench_verdict::threshold_failed);
    CHECK(any_contains(first_failed.reasons, "no knee: the first step, 100 jobs/s, failed"));
    CHECK(any_contains(first_failed.reasons, "100 jobs/s: made up to fail"));
}

TEST_CASE("rate sweep: the table has a line a step, the failed step's reasons and the knee; --json the same",
          "[client][rate_sweep]") {
    const bench_report base = base_report();
    std::vector<sweep_step> run = steps({true, true, false});
    run[2].late = 7;
    run[2].errors = 3;
    const sweep_result r = conclude_sweep(plan(100, 500, 100), run);
    const std::string table = sweep_table(r, base, {});
    INFO(table);
    CHECK(table.find("rate sweep 100:500:100 jobs/s") != std::string::npos);
    CHECK(table.find("a step passes on: no threshold given: no error, not fallen behind") != std::string::npos);
    std::istringstream lines(table);
    std::vector<std::vector<std::string>> rows;
    for (std::string line; std::getline(lines, line);) {
        std::istringstream words(line);
        std::vector<std::string> w{std::istream_iterator<std::string>(words), {}};
        if (w.size() == 9 && std::isdigit(static_cast<unsigned char>(w[0][0]))) rows.push_back(w);
    }
    REQUIRE(rows.size() == 3);
    for (std::size_t i = 0; i < rows.size(); ++i) {
        CHECK(std::stod(rows[i][0]) == run[i].offered);
        CHECK(rows[i][8] == (run[i].passed() ? "pass" : "FAIL"));
    }
    CHECK(rows[2][6] == "3");  // errors
    CHECK(rows[2][7] == "7");  // late
    CHECK(table.find("300 jobs/s failed: made up to fail") != std::string::npos);
    CHECK(table.find("knee: 200 jobs/s") != std::string::npos);
    CHECK(table.find("stopped after 300 jobs/s failed") != std::string::npos);

    const json j = json::parse(sweep_json(r, base, {}));
    CHECK(j["mode"] == "sweep");
    REQUIRE(j["steps"].size() == 3);
    CHECK(j["steps"][0]["offered_rate"] == 100);
    CHECK(j["steps"][2]["passed"] == false);
    CHECK(j["knee"]["rate"] == 200);
    CHECK(j["knee"]["step"] == 1);
    CHECK(j["stopped_early"] == true);
    CHECK(j["exit_status"] == 0);
    CHECK(j["sweep"]["step_seconds"] == 1);

    const sweep_result none = conclude_sweep(plan(100, 500, 100), steps({false}));
    CHECK(sweep_table(none, base, {}).find("knee: none, the first step failed") != std::string::npos);
    const json jn = json::parse(sweep_json(none, base, {}));
    CHECK(jn["knee"].is_null());
    CHECK(jn["exit_status"] == bench_verdict::threshold_failed);
    CHECK_FALSE(jn["reasons"].empty());
}

namespace {

struct fflight_run {
    int status = -1;
    std::string out, err, command;
};

std::ostream& operator<<(std::ostream& os, const fflight_run& r) {
    return os << "$ " << r.command << "\nexit " << r.status << "\n--- stdout:\n" << r.out << "--- stderr:\n" << r.err;
}

// Runs $FFLIGHT with `args` (no shell metacharacters in them), stdout and stderr captured.
fflight_run run_fflight(const std::vector<std::string>& args) {
    const char* exe = std::getenv("FFLIGHT");
    if (!exe || !*exe) FAIL("set FFLIGHT to the fflight binary (ctest does)");
    test::temp_dir dir("fflight_sweep_run");
    fflight_run r;
    r.command = exe;
    for (const auto& a : args) r.command += " " + a;
    std::FILE* p = ::popen((r.command + " </dev/null 2>" + dir.file("err")).c_str(), "r");
    REQUIRE(p);
    char buf[4096];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) r.out.append(buf, n);
    const int status = ::pclose(p);
    r.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::ifstream err(dir.file("err"));
    r.err.assign(std::istreambuf_iterator<char>(err), {});
    return r;
}

// The table's step lines: offered/s, achieved/s, p50, p99, p99.9, max, errors, late, verdict.
std::vector<std::vector<std::string>> table_rows(const std::string& out) {
    std::istringstream lines(out);
    std::vector<std::vector<std::string>> rows;
    for (std::string line; std::getline(lines, line);) {
        std::istringstream words(line);
        std::vector<std::string> w{std::istream_iterator<std::string>(words), {}};
        if (w.size() == 9 && std::isdigit(static_cast<unsigned char>(w[0][0]))) rows.push_back(w);
    }
    return rows;
}

}  // namespace

TEST_CASE("fflight bench --rate-sweep refuses bad values and the options it excludes, exit 2", "[client][rate_sweep]") {
    const std::vector<std::string> sweep = {"bench", "--server", "127.0.0.1:1", "--rate-sweep", "10:100:10"};
    for (const auto& [extra, why] : std::vector<std::pair<std::vector<std::string>, std::string>>{
             {{"--rate", "10"}, "--rate-sweep and --rate exclude each other"},
             {{"--requests", "10"}, "--rate-sweep and --requests exclude each other"},
             {{"--duration", "10"}, "--rate-sweep and --duration exclude each other"},
             {{"--concurrency", "4"}, "--rate-sweep and --concurrency exclude each other"},
             {{"--warmup-requests", "4"}, "--rate-sweep and --warmup-requests exclude each other"},
             {{"--interval", "1"}, "--rate-sweep and --interval exclude each other"},
             {{"--hdr-out", "x.hlog"}, "--rate-sweep and --hdr-out exclude each other"},
             {{"--step-duration", "0"}, "--step-duration: '0' is no time at all"},
             {{"--step-duration", "-1"}, "--step-duration"}}) {
        std::vector<std::string> args = sweep;
        args.insert(args.end(), extra.begin(), extra.end());
        const fflight_run r = run_fflight(args);
        INFO(r);
        CHECK(r.status == 2);
        CHECK(r.err.find(why) != std::string::npos);
    }
    const fflight_run alone = run_fflight({"bench", "--server", "127.0.0.1:1", "--step-duration", "1"});
    INFO(alone);
    CHECK(alone.status == 2);
    CHECK(alone.err.find("--step-duration is for --rate-sweep") != std::string::npos);
    const fflight_run bad = run_fflight({"bench", "--server", "127.0.0.1:1", "--rate-sweep", "0:10:1"});
    INFO(bad);
    CHECK(bad.status == 2);
    CHECK(bad.err.find("FROM is not over zero") != std::string::npos);
    const fflight_run help = run_fflight({"bench", "--help"});
    CHECK(help.out.find("--rate-sweep FROM:TO:STEP") != std::string::npos);
    CHECK(help.out.find("0 when a knee was found, 3 when even the first step failed") != std::string::npos);
}

TEST_CASE("fflight bench --rate-sweep finds the knee of a server slowed on purpose, below the top rate",
          "[client][rate_sweep][rate_sweep_server]") {
    // The CPU reference on two devices, one job at a time each and two waiting at most (beyond,
    // 'busy'): a job of 1024 vertices and 32 lights takes it milliseconds (about 100 jobs/s on this
    // 2-core machine, loaded), so 20 jobs/s is easy and 2020 far over what it can do.
    const test::server_process s =
        test::server_process::start({"--device", "reference", "--max-batch", "1", "--max-queue", "2"});
    test::temp_dir dir("fflight_sweep");
    const double top = 4020;
    const fflight_run r = run_fflight({"bench", "--server", s.address().to_string(), "--rate-sweep", "20:4020:2000",
                                       "--step-duration", "1", "--warmup", "0.2", "--vertices", "1024", "--lights",
                                       "32", "--connections", "4", "--plot", dir.file("sweep.png")});
    INFO(r);
    CHECK(r.status == 0);
    const auto rows = table_rows(r.out);
    REQUIRE(rows.size() >= 2);
    CHECK(rows.size() <= 3);
    // The steps in order, rates rising by the step; every one passed but the last, where it stopped.
    for (std::size_t i = 0; i < rows.size(); ++i) CHECK(std::stod(rows[i][0]) == 20 + 2000.0 * static_cast<double>(i));
    for (std::size_t i = 0; i + 1 < rows.size(); ++i) CHECK(rows[i][8] == "pass");
    CHECK(rows.back()[8] == "FAIL");
    const double knee = std::stod(rows[rows.size() - 2][0]);
    CHECK(knee < top);
    CHECK(r.out.find("knee: " + rows[rows.size() - 2][0] + " jobs/s") != std::string::npos);
    CHECK(r.err.find("step 1 of 3, 20 jobs/s") != std::string::npos);

    // The plot: a PNG of the sweep figure's size.
    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    REQUIRE(png_image_begin_read_from_file(&image, dir.file("sweep.png").c_str()) != 0);
    const figure expected = sweep_figure("", {}, std::nullopt);
    CHECK(image.width == static_cast<png_uint_32>(expected.image.width()));
    CHECK(image.height == static_cast<png_uint_32>(expected.image.height()));
    png_image_free(&image);

    // A single run's plot on the same server: its intervals by default, without their stderr lines.
    const fflight_run single =
        run_fflight({"bench", "--server", s.address().to_string(), "--rate", "20", "--requests", "10", "--warmup",
                     "0.1", "--vertices", "1024", "--plot", dir.file("run.png")});
    INFO(single);
    CHECK(single.status == 0);
    CHECK(single.err.find(" s +") == std::string::npos);  // no interval line ("0.25 s +0.25 s: ...")
    png_image run{};
    run.version = PNG_IMAGE_VERSION;
    REQUIRE(png_image_begin_read_from_file(&run, dir.file("run.png").c_str()) != 0);
    const figure run_expected = run_figure("", {}, histogram());
    CHECK(run.width == static_cast<png_uint_32>(run_expected.image.width()));
    CHECK(run.height == static_cast<png_uint_32>(run_expected.image.height()));
    png_image_free(&run);
}
