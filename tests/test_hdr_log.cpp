// HdrHistogram's V2 encoding and interval log (client/hdr_log), and fflight
// report's merge of runs (client/report_cmd): without a server, but for one
// short end-to-end run of fflight bench --hdr-out and fflight report.
#include <sys/wait.h>
#include <zlib.h>

#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "fflight/report_codec.hpp"
#include "hdr_log.hpp"
#include "report_cmd.hpp"
#include "server_process.hpp"
#include "test_support.hpp"

using namespace fflight;
using namespace fflight::client;

namespace {

const double percentiles[] = {0, 1, 10, 25, 50, 75, 90, 99, 99.9, 99.99, 100};

// The big-endian bytes of a V2 header as HdrHistogram_c's hdr_encode_compressed fills
// encoding_flyweight_v1_t: cookie, payload_len, normalizing_index_offset, significant_figures,
// lowest_discernible_value, highest_trackable_value, conversion_ratio_bits.
std::vector<std::uint8_t> v2_header(std::uint32_t payload, std::uint64_t highest) {
    std::vector<std::uint8_t> out;
    const auto put = [&](std::uint64_t v, int bytes) {
        for (int i = bytes - 1; i >= 0; --i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    };
    put(0x1c849313, 4);  // V2_ENCODING_COOKIE | 0x10 (word size 1: ZigZag LEB128)
    put(payload, 4);
    put(0, 4);
    put(2, 4);
    put(1, 8);
    put(highest, 8);
    put(0x3ff0000000000000, 8);  // 1.0
    return out;
}

constexpr std::uint64_t an_hour_ns = 3'600'000'000'000;

void require_same(const histogram& a, const histogram& b) {
    REQUIRE(a.count() == b.count());
    REQUIRE(a.min() == b.min());
    REQUIRE(a.max() == b.max());
    REQUIRE(a.sum() == b.sum());
    for (std::size_t i = 0; i < histogram::bucket_count; ++i) REQUIRE(a.count_at(i) == b.count_at(i));
    for (const double p : percentiles) REQUIRE(a.percentile(p) == b.percentile(p));
}

// Latencies in ns: log-normal around a millisecond, a tail to a second.
std::vector<std::uint64_t> latencies(std::size_t n, unsigned seed) {
    std::mt19937_64 gen(seed);
    std::lognormal_distribution<double> d(std::log(1e6), 1.0);
    std::vector<std::uint64_t> out;
    for (std::size_t i = 0; i < n; ++i) out.push_back(static_cast<std::uint64_t>(std::min(d(gen), 1e9)) + 1);
    return out;
}

bench_report a_run(const std::vector<std::uint64_t>& values, double seconds) {
    bench_report r;
    r.settings.servers = server_address::parse_list("127.0.0.1:7878");
    r.settings.open_loop = true;
    r.settings.rate = static_cast<double>(values.size()) / seconds;
    r.settings.connections = 4;
    r.encoding = "binary";
    r.format = "float32";
    r.vertices = 1000;
    r.lights = 8;
    r.seconds = seconds;
    r.cpu_cores = 0.25;
    for (const auto v : values) {
        r.t.corrected.record(v);
        r.t.uncorrected.record(v / 2 + 1);
        r.t.send_lateness.record(v / 100 + 1);
    }
    r.t.jobs = values.size();
    r.t.sent = values.size();
    r.t.bytes_out = 1000 * values.size();
    r.t.bytes_in = 2000 * values.size();
    r.t.errors["timeout"] = 2;
    r.t.queue_us = 10.0 * static_cast<double>(values.size());
    return r;
}

logged_run through_log(const bench_report& r, double start) {
    std::stringstream text;
    write_hlog(text, to_hlog({r, start}));
    return from_hlog(read_hlog(text));
}

}  // namespace

TEST_CASE("hdr_log: a tiny histogram's V2 encoding is HdrHistogram_c's, byte for byte", "[client][hdr]") {
    histogram h;
    for (const std::uint64_t v : {1, 1, 3, 300}) h.record(v);
    // HdrHistogram at 2 significant digits: 300 is in bucket 1 (values 256..511 by 2), sub-bucket
    // 300 >> 1 = 150, counts index (1 + 1) << 7 + (150 - 128) = 278. Counts 0..278, as ZigZag:
    // index 0 empty (a run of 1: -1 -> 0x01), index 1 twice (2 -> 0x04), index 2 empty (0x01),
    // index 3 once (0x02), indexes 4..277 empty (-274 -> 547 = 0x223 -> LEB128 0xa3 0x04), 278 once.
    const std::vector<std::uint8_t> counts = {0x01, 0x04, 0x01, 0x02, 0xa3, 0x04, 0x02};
    REQUIRE(histogram::index_of(300) == 278);
    std::vector<std::uint8_t> expected = v2_header(static_cast<std::uint32_t>(counts.size()), an_hour_ns);
    expected.insert(expected.end(), counts.begin(), counts.end());
    REQUIRE(hdr_encode(h) == expected);

    // Compressed: cookie V2_COMPRESSION_COOKIE | 0x10, the length, then zlib's compress() of the
    // encoding (HdrHistogram_c calls compress() at its default level).
    const std::vector<std::uint8_t> bytes = base64_decode(hdr_encode_compressed_base64(h));
    uLongf length = compressBound(static_cast<uLong>(expected.size()));
    std::vector<std::uint8_t> deflated(length);
    REQUIRE(compress(deflated.data(), &length, expected.data(), static_cast<uLong>(expected.size())) == Z_OK);
    deflated.resize(length);
    std::vector<std::uint8_t> wrapped = {0x1c,
                                         0x84,
                                         0x93,
                                         0x14,
                                         static_cast<std::uint8_t>(length >> 24),
                                         static_cast<std::uint8_t>(length >> 16),
                                         static_cast<std::uint8_t>(length >> 8),
                                         static_cast<std::uint8_t>(length)};
    wrapped.insert(wrapped.end(), deflated.begin(), deflated.end());
    REQUIRE(bytes == wrapped);
    // Java's and hdr-histogram-js's logs start every histogram so: the cookie's base64.
    REQUIRE(hdr_encode_compressed_base64(h).rfind("HISTF", 0) == 0);
}

TEST_CASE("hdr_log: an empty histogram, a count of nine LEB128 bytes, a max over an hour", "[client][hdr]") {
    histogram empty;
    std::vector<std::uint8_t> expected = v2_header(1, an_hour_ns);
    expected.push_back(0x01);  // the one bucket up to the max (0), empty
    REQUIRE(hdr_encode(empty) == expected);
    require_same(hdr_decode_compressed_base64(hdr_encode_compressed_base64(empty)), empty);

    // ZigZag of 2^62 + 5 is 2^63 + 10: 0x8a, seven 0x80, and the ninth byte whole (0x80), as
    // zig_zag_encode_i64 writes it.
    histogram big;
    big.add_at(0, (std::uint64_t{1} << 62) + 5);
    const std::vector<std::uint8_t> encoded = hdr_encode(big);
    REQUIRE(std::vector<std::uint8_t>(encoded.begin() + 40, encoded.end()) ==
            std::vector<std::uint8_t>{0x8a, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80});
    REQUIRE(hdr_decode_compressed_base64(hdr_encode_compressed_base64(big)).count_at(0) ==
            (std::uint64_t{1} << 62) + 5);

    // A max past the hour is the highest trackable value.
    histogram late;
    late.record(5 * an_hour_ns);
    const std::vector<std::uint8_t> late_bytes = hdr_encode(late);
    std::uint64_t highest = 0;
    for (int i = 24; i < 32; ++i) highest = (highest << 8) | late_bytes[static_cast<std::size_t>(i)];
    REQUIRE(highest == 5 * an_hour_ns);
}

TEST_CASE("hdr_log: base64 as RFC 4648's test vectors, and bad text refused", "[client][hdr]") {
    const std::pair<std::string, std::string> vectors[] = {{"", ""},
                                                           {"f", "Zg=="},
                                                           {"fo", "Zm8="},
                                                           {"foo", "Zm9v"},
                                                           {"foob", "Zm9vYg=="},
                                                           {"fooba", "Zm9vYmE="},
                                                           {"foobar", "Zm9vYmFy"}};
    for (const auto& [plain, coded] : vectors) {
        const std::vector<std::uint8_t> bytes(plain.begin(), plain.end());
        REQUIRE(base64_encode(bytes) == coded);
        REQUIRE(base64_decode(coded) == bytes);
    }
    REQUIRE_THROWS_WITH(base64_decode("Zm9"), Catch::Contains("multiple of 4"));
    REQUIRE_THROWS_WITH(base64_decode("Zm9*"), Catch::Contains("bad base64"));
    REQUIRE_THROWS_WITH(base64_decode("Z=9v"), Catch::Contains("bad base64"));
    REQUIRE_THROWS_WITH(hdr_decode_compressed_base64("Zm9vYmFy"), Catch::Contains("cookie"));
}

TEST_CASE("hdr_log: a log written and read back has every count, min, max and percentile", "[client][hdr]") {
    hlog log;
    log.start_time = 1766023396.25;
    log.fields["note"] = "x y";
    std::vector<histogram> recorded(2);
    for (int tag = 0; tag < 2; ++tag) {
        for (const auto v : latencies(20000, 7u + static_cast<unsigned>(tag))) recorded[tag].record(v);
        log.entries.push_back({tag ? "uncorrected" : "corrected", 0, 2.5, packed_histogram::pack(recorded[tag])});
    }
    std::stringstream text;
    write_hlog(text, log);
    const std::string written = text.str();
    std::istringstream lines(written);
    std::string line;
    std::getline(lines, line);
    REQUIRE(line == "#[Histogram log format version 1.3]");
    std::getline(lines, line);
    REQUIRE(line.rfind("#[StartTime: 1766023396.250 (seconds since epoch), ", 0) == 0);
    int entries = 0;
    bool legend = false;
    while (std::getline(lines, line)) {
        if (line[0] == '#') REQUIRE(line.size() < 127);  // HdrHistogram_c reads header lines of up to 127
        if (line == "\"StartTimestamp\",\"Interval_Length\",\"Interval_Max\",\"Interval_Compressed_Histogram\"")
            legend = true;
        if (line.rfind("Tag=", 0) == 0) {
            REQUIRE(legend);
            char max[32];
            std::snprintf(max, sizeof max, "%.6f", static_cast<double>(recorded[entries].max()) / 1e6);
            REQUIRE(line.rfind("Tag=" + log.entries[entries].tag + ",0.000,2.500," + max + ",HISTF", 0) == 0);
            ++entries;
        }
    }
    REQUIRE(entries == 2);

    std::istringstream in(written);
    const hlog back = read_hlog(in);
    REQUIRE(back.start_time == Approx(log.start_time).margin(1e-3));
    REQUIRE(back.fields.at("note") == "x y");
    REQUIRE(back.entries.size() == 2);
    for (int i = 0; i < 2; ++i) {
        REQUIRE(back.entries[i].tag == log.entries[i].tag);
        REQUIRE(back.entries[i].length_s == 2.5);
        require_same(back.entries[i].h.unpack(), recorded[i]);
    }
}

TEST_CASE("hdr_log: a broken line is refused naming its line", "[client][hdr]") {
    std::istringstream in("#[Histogram log format version 1.3]\n\"StartTimestamp\"\nTag=corrected,0.000,1.000\n");
    REQUIRE_THROWS_WITH(read_hlog(in), Catch::Contains("line 3"));
    std::istringstream bad("Tag=corrected,0.000,1.000,1.0,HISTFAAAAA==\n");
    REQUIRE_THROWS_WITH(read_hlog(bad), Catch::Contains("line 1"));
}

TEST_CASE("fflight report: two runs merged equal one run of all their jobs", "[client][hdr]") {
    const std::vector<std::uint64_t> all = latencies(30000, 11);
    std::vector<std::uint64_t> first, second;
    for (std::size_t i = 0; i < all.size(); ++i) (i % 3 ? first : second).push_back(all[i]);
    const bench_report whole = a_run(all, 2.0);

    // At once (two machines on one server): the union of the spans is one run's 2 s.
    const std::vector<logged_run> runs = {through_log(a_run(first, 2.0), 1000.0),
                                          through_log(a_run(second, 2.0), 1000.0)};
    const bench_report merged = merge_runs(runs, {"a.hlog", "b.hlog"});
    REQUIRE(merged.t.jobs == all.size());
    require_same(merged.t.corrected, whole.t.corrected);
    require_same(merged.t.uncorrected, whole.t.uncorrected);
    require_same(merged.t.send_lateness, whole.t.send_lateness);
    REQUIRE(merged.t.errors.at("timeout") == 4);
    REQUIRE(merged.t.bytes_out == whole.t.bytes_out);
    REQUIRE(merged.t.queue_us == Approx(whole.t.queue_us));
    REQUIRE(merged.seconds == Approx(2.0));
    REQUIRE(merged.settings.rate == Approx(runs[0].report.settings.rate + runs[1].report.settings.rate));
    REQUIRE(merged.settings.connections == 8);
    REQUIRE(merged.settings.servers.size() == 1);
    REQUIRE(merged.cpu_cores == Approx(0.5));
    REQUIRE(merged.verdict.exit_status == 1);  // the timeouts
    const bench_summary s = merged.summary(), w = whole.summary();
    REQUIRE(s.jobs_per_s == Approx(w.jobs_per_s));
    REQUIRE(s.latency_ms.p99 == w.latency_ms.p99);
    REQUIRE(s.latency_ms.max == w.latency_ms.max);
    REQUIRE(s.latency_ms.mean == Approx(w.latency_ms.mean));
    // Its throughput in vertices is every job's (a merged tally has no classes of jobs).
    REQUIRE(s.vertices_per_s > 0);
    REQUIRE(s.vertices_per_s == Approx(w.vertices_per_s));
    REQUIRE(s.vertex_lights_per_s == Approx(w.vertex_lights_per_s));

    // One after the other: their seconds add up; overlapping by one of two seconds: three.
    const auto seconds_of = [&](double start_b) {
        return merge_runs({through_log(a_run(first, 2.0), 1000.0), through_log(a_run(second, 2.0), start_b)},
                          {"a", "b"})
            .seconds;
    };
    REQUIRE(seconds_of(1010.0) == Approx(4.0));
    REQUIRE(seconds_of(1001.0) == Approx(3.0));
}

TEST_CASE("fflight bench --hdr-out with --interval: a line an interval a tag, adding up to the run", "[client][hdr]") {
    const std::vector<std::uint64_t> all = latencies(5000, 5);
    bench_report r = a_run(all, 3.0);
    histogram parts[3][2];
    for (std::size_t i = 0; i < all.size(); ++i) {
        parts[i % 3][0].record(all[i]);
        parts[i % 3][1].record(all[i] / 2 + 1);
    }
    for (std::size_t k = 0; k < 3; ++k) {
        bench_interval in;
        in.start_s = static_cast<double>(k);
        in.seconds = 1.0;
        r.t.intervals.push_back(in);
        r.t.interval_histograms.push_back({packed_histogram::pack(parts[k][0]), packed_histogram::pack(parts[k][1])});
    }
    const hlog log = to_hlog({r, 50.0});
    REQUIRE(log.entries.size() == 3 * 2 + 1);  // and send_lateness's one line
    for (std::size_t k = 0; k < 3; ++k) {
        REQUIRE(log.entries[2 * k].tag == "corrected");
        REQUIRE(log.entries[2 * k + 1].tag == "uncorrected");
        REQUIRE(log.entries[2 * k].start_s == static_cast<double>(k));
        REQUIRE(log.entries[2 * k].h.count == parts[k][0].count());
    }
    const logged_run back = through_log(r, 50.0);
    require_same(back.report.t.corrected, r.t.corrected);
    require_same(back.report.t.uncorrected, r.t.uncorrected);

    // Intervals that miss jobs (a warm-up by requests has none): the run's line alone.
    r.t.interval_histograms.pop_back();
    r.t.intervals.pop_back();
    const hlog whole = to_hlog({r, 50.0});
    REQUIRE(whole.entries.size() == 3);
    REQUIRE(whole.entries[0].h.count == all.size());
}

TEST_CASE("fflight report: a --json report read back has its histograms exact and its counts", "[client][hdr]") {
    bench_report r = a_run(latencies(3000, 9), 2.0);
    r.start_time = 1766023396.5;
    r.t.warmup_errors["busy"] = 3;
    r.t.sent_late = 7;
    const logged_run back = from_json(encode_bench_report(r.summary()));
    REQUIRE(back.start_time == r.start_time);
    require_same(back.report.t.corrected, r.t.corrected);
    require_same(back.report.t.uncorrected, r.t.uncorrected);
    require_same(back.report.t.send_lateness, r.t.send_lateness);
    REQUIRE(back.report.t.jobs == r.t.jobs);
    REQUIRE(back.report.t.errors == r.t.errors);
    REQUIRE(back.report.t.warmup_errors == r.t.warmup_errors);
    REQUIRE(back.report.t.sent_late == 7);
    REQUIRE(back.report.t.bytes_out == r.t.bytes_out);
    REQUIRE(back.report.t.queue_us == Approx(r.t.queue_us));
    REQUIRE(back.report.seconds == r.seconds);
    REQUIRE(back.report.settings.rate == r.settings.rate);
    REQUIRE(back.report.settings.open_loop);
    REQUIRE(back.report.vertices == r.vertices);
    // A report merged with a log of the same jobs: the same as two logs.
    const bench_report from_both = merge_runs({back, through_log(r, r.start_time)}, {"a.json", "b.hlog"});
    const bench_report from_logs =
        merge_runs({through_log(r, r.start_time), through_log(r, r.start_time)}, {"a.hlog", "b.hlog"});
    require_same(from_both.t.corrected, from_logs.t.corrected);
    REQUIRE(from_both.t.jobs == from_logs.t.jobs);

    nlohmann::json j = nlohmann::json::parse(encode_bench_report(r.summary()));
    j.erase("histograms");
    REQUIRE_THROWS_WITH(from_json(j.dump()), Catch::Contains("without its histograms"));
    j = nlohmann::json::parse(encode_bench_report(r.summary()));
    j["histograms"]["corrected"]["count"] = 1;
    REQUIRE_THROWS_WITH(from_json(j.dump()), Catch::Contains("histograms.corrected counts 3000"));
    REQUIRE_THROWS_WITH(from_json("{\"x\": 1}"), Catch::Contains("not a report of fflight bench"));
    REQUIRE_THROWS_WITH(from_json("{\"x\""), Catch::Contains("not a report"));
}

TEST_CASE("fflight report: a log of another job, unit or writer is refused, saying why", "[client][hdr]") {
    const std::vector<std::uint64_t> values = latencies(100, 3);
    bench_report other = a_run(values, 1.0);
    other.vertices = 500;
    REQUIRE_THROWS_WITH(merge_runs({through_log(a_run(values, 1.0), 0), through_log(other, 0)}, {"a.hlog", "b.hlog"}),
                        Catch::Contains("b.hlog") && Catch::Contains("job"));
    hlog log = to_hlog({a_run(values, 1.0), 0});
    log.fields["jobs"] = "12x";
    REQUIRE_THROWS_WITH(from_hlog(log), Catch::Contains("'#[fflight jobs: 12x]' is not a count"));
    log.fields["jobs"] = "100";
    log.fields["seconds"] = "soon";
    REQUIRE_THROWS_WITH(from_hlog(log), Catch::Contains("'#[fflight seconds: soon]' is not a number"));
    log.fields["seconds"] = "1";
    REQUIRE_NOTHROW(from_hlog(log));
    log.fields["unit"] = "us";
    REQUIRE_THROWS_WITH(from_hlog(log), Catch::Contains("'us'"));
    log.fields["unit"] = "ns";
    log.fields["classes"] = "2";  // a mixed run: no per-class figures in the log to merge
    REQUIRE_THROWS_WITH(from_hlog(log), Catch::Contains("a run of mixed jobs (2 classes"));
    REQUIRE_THROWS_WITH(from_json("{\"jobs\": 1, \"latency_ms\": {}, \"classes\": [{}, {}]}"),
                        Catch::Contains("a run of mixed jobs (2 classes"));
    log.fields.clear();
    REQUIRE_THROWS_WITH(from_hlog(log), Catch::Contains("not a log of fflight bench --hdr-out"));
}

namespace {

struct ran {
    int status = -1;
    std::string out, err;
};

// $FFLIGHT with `args` (no shell quoting needed: the test's own paths and numbers).
ran run_fflight_here(const std::string& args, const fflight::test::temp_dir& dir) {
    const char* exe = std::getenv("FFLIGHT");
    if (!exe || !*exe) FAIL("set FFLIGHT to the fflight binary (ctest does)");
    const std::string out = dir.file("out.txt"), err = dir.file("err.txt");
    const int rc = std::system((std::string(exe) + " " + args + " </dev/null >" + out + " 2>" + err).c_str());
    ran r;
    r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    std::ifstream o(out), e(err);
    std::stringstream so, se;
    so << o.rdbuf();
    se << e.rdbuf();
    r.out = so.str();
    r.err = se.str();
    return r;
}

}  // namespace

TEST_CASE("fflight report merges two bench runs' --hdr-out logs: jobs the sum", "[client][hdr][hdr_e2e]") {
    fflight::test::server_process s = fflight::test::server_process::start();
    fflight::test::temp_dir dir("fflight_hdr");
    const std::string bench = "bench --server " + s.address().to_string() +
                              " --concurrency 2 --requests 40 --warmup 0 --vertices 100 --lights 1 --json";
    std::uint64_t jobs = 0;
    for (const char* name : {"a", "b"}) {
        const std::string interval = name[0] == 'a' ? " --interval 0.05" : "";
        const ran r = run_fflight_here(bench + interval + " --hdr-out " + dir.file(std::string(name) + ".hlog"), dir);
        INFO(r.err);
        REQUIRE(r.status == 0);
        fflight::test::write_file(dir.file(std::string(name) + ".json"), r.out);
        jobs += nlohmann::json::parse(r.out).at("jobs").get<std::uint64_t>();
    }
    REQUIRE(jobs == 80);
    const ran merged = run_fflight_here("report " + dir.file("a.hlog") + " " + dir.file("b.hlog") + " --json", dir);
    INFO(merged.err);
    REQUIRE(merged.status == 0);
    const nlohmann::json report = nlohmann::json::parse(merged.out);
    REQUIRE(report.at("jobs").get<std::uint64_t>() == jobs);
    REQUIRE(report.at("connections").get<std::uint64_t>() == 4);

    const ran text = run_fflight_here("report " + dir.file("a.hlog") + " " + dir.file("b.hlog"), dir);
    REQUIRE(text.status == 0);
    REQUIRE(text.out.find(": 80 jobs, 0 errors") != std::string::npos);

    // The --json reports merge as the logs do.
    const ran reports = run_fflight_here("report " + dir.file("a.json") + " " + dir.file("b.json") + " --json", dir);
    INFO(reports.err);
    REQUIRE(reports.status == 0);
    const nlohmann::json from_reports = nlohmann::json::parse(reports.out);
    REQUIRE(from_reports.at("jobs").get<std::uint64_t>() == jobs);
    REQUIRE(from_reports.at("latency_ms") == report.at("latency_ms"));
    REQUIRE(from_reports.at("histograms") == report.at("histograms"));

    fflight::test::write_file(dir.file("c.json"), "{\"jobs\": 3}\n");
    const ran wrong = run_fflight_here("report " + dir.file("a.json") + " " + dir.file("c.json"), dir);
    REQUIRE(wrong.status == 1);
    REQUIRE(wrong.err.find(dir.file("c.json") + ": not a report of fflight bench") != std::string::npos);
}

TEST_CASE("fflight bench --hdr-out: a path it cannot write fails before the run, naming it", "[client][hdr]") {
    fflight::test::temp_dir dir("fflight_hdr");
    // Nothing listens on port 1: the run would count connection errors, had it started.
    const ran r = run_fflight_here(
        "bench --server 127.0.0.1:1 --requests 1 --warmup 0 --hdr-out " + dir.file("no/such/dir/x.hlog"), dir);
    REQUIRE(r.status == 1);
    REQUIRE(r.err.find("cannot write " + dir.file("no/such/dir/x.hlog") + ": No such file or directory") !=
            std::string::npos);
    REQUIRE(r.err.find("connection_error") == std::string::npos);
}
