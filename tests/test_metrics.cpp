// The server's metrics (server/metrics.*) without a server: the Prometheus
// text is well formed (every family with real help and a type, every sample
// of a declared family, numbers in their shortest exact form, histograms
// cumulative), counts land under the op and outcome recorded, and the
// `stats` snapshot agrees with the text.
#include <catch2/catch.hpp>

#include <charconv>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "fflight/version.hpp"
#include "metrics.hpp"

using namespace fflight;
using fflight::server::gauge_reading;
using fflight::server::histogram;
using fflight::server::metrics;

namespace {

struct family {
    std::string help, type;
};

struct sample {
    std::string name, labels, value;
};

struct exposition {
    std::map<std::string, family> families;
    std::vector<sample> samples;
};

// Reads the text format 0.0.4 as a scraper would; fails the test on a line
// it cannot read.
exposition read_exposition(const std::string& text) {
    exposition e;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
        INFO("line: " << line);
        REQUIRE(!line.empty());
        if (line.rfind("# HELP ", 0) == 0) {
            const auto rest = line.substr(7), name = rest.substr(0, rest.find(' '));
            REQUIRE(name.size() < rest.size());
            e.families[name].help = rest.substr(name.size() + 1);
        } else if (line.rfind("# TYPE ", 0) == 0) {
            const auto rest = line.substr(7), name = rest.substr(0, rest.find(' '));
            REQUIRE(e.families.count(name) == 1);  // HELP comes first
            e.families[name].type = rest.substr(name.size() + 1);
        } else {
            REQUIRE(line[0] != '#');
            const auto space = line.rfind(' ');
            REQUIRE(space != std::string::npos);
            std::string series = line.substr(0, space), labels;
            if (const auto brace = series.find('{'); brace != std::string::npos) {
                REQUIRE(series.back() == '}');
                labels = series.substr(brace + 1, series.size() - brace - 2);
                series.resize(brace);
            }
            e.samples.push_back({series, labels, line.substr(space + 1)});
        }
    }
    return e;
}

// The family a sample belongs to (histograms' _bucket, _sum and _count).
std::string family_of(const exposition& e, const std::string& name) {
    if (e.families.count(name)) return name;
    for (const char* suffix : {"_bucket", "_sum", "_count"}) {
        const std::string s = suffix;
        if (name.size() > s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0) {
            const auto base = name.substr(0, name.size() - s.size());
            if (e.families.count(base) && e.families.at(base).type == "histogram") return base;
        }
    }
    return "";
}

// Whether `text` is the shortest form std::to_chars writes for its value.
bool shortest(const std::string& text) {
    if (text == "+Inf" || text == "-Inf" || text == "NaN") return true;
    double v = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc{} || end != text.data() + text.size()) return false;
    char buf[32];
    const auto [out, ec2] = std::to_chars(buf, buf + sizeof buf, v);
    return ec2 == std::errc{} && std::string(buf, out) == text;
}

double value_of(const exposition& e, const std::string& name, const std::string& labels = "") {
    for (const auto& s : e.samples) {
        if (s.name == name && s.labels == labels) return std::stod(s.value);
    }
    FAIL("no sample " << name << "{" << labels << "}");
    return 0;
}

}  // namespace

TEST_CASE("metrics: every family has real help and a type, every sample a family, every number its shortest form",
          "[metrics]") {
    metrics m;
    m.set_gauge_source([] {
        return std::vector<gauge_reading>{{"queue_depth", "Jobs waiting for a device.", 3},
                                          {"ready", "1 while the server takes jobs.", 1}};
    });
    m.record(op_kind::light, true, error_code::internal, 0.00123);
    m.record_job(1000, job_stats{});
    const auto e = read_exposition(m.prometheus_text());
    REQUIRE(!e.families.empty());
    for (const auto& [name, f] : e.families) {
        INFO(name);
        CHECK(name.rfind("fflight_", 0) == 0);
        CHECK(f.help.size() > 10);
        CHECK(f.help.find("(gauge)") == std::string::npos);
        CHECK(f.help != name);
        CHECK((f.type == "counter" || f.type == "gauge" || f.type == "histogram"));
    }
    std::set<std::string> seen;
    for (const auto& s : e.samples) {
        INFO(s.name << "{" << s.labels << "} " << s.value);
        const auto f = family_of(e, s.name);
        CHECK(!f.empty());
        seen.insert(f);
        CHECK(shortest(s.value));
        if (const auto le = s.labels.find("le=\""); le != std::string::npos) {
            CHECK(shortest(s.labels.substr(le + 4, s.labels.size() - le - 5)));
        }
    }
    CHECK(seen.size() == e.families.size());  // no family without a sample
    CHECK(value_of(e, "fflight_queue_depth") == 3);
    CHECK(value_of(e, "fflight_ready") == 1);
    CHECK(value_of(e, "fflight_build_info", "version=\"" + std::string(build_version) + "\"") == 1);
}

TEST_CASE("metrics: requests count under the op and outcome recorded, and the snapshot agrees", "[metrics]") {
    metrics m;
    m.record(op_kind::health, false, error_code::parse_error, 0.001);
    m.record(op_kind::light, false, error_code::too_large, 0.002);
    m.record(op_kind::light, true, error_code::internal, 0.003);
    m.record(op_kind::light, true, error_code::internal, 0.004);
    m.record_job(500, job_stats{});
    m.record_job(700, job_stats{});
    m.add_bytes_in(123);
    m.add_bytes_out(456);
    const auto e = read_exposition(m.prometheus_text());
    CHECK(value_of(e, "fflight_requests_total", "op=\"health\",outcome=\"parse_error\"") == 1);
    CHECK(value_of(e, "fflight_requests_total", "op=\"light\",outcome=\"parse_error\"") == 0);
    CHECK(value_of(e, "fflight_requests_total", "op=\"light\",outcome=\"too_large\"") == 1);
    CHECK(value_of(e, "fflight_requests_total", "op=\"light\",outcome=\"ok\"") == 2);
    CHECK(value_of(e, "fflight_jobs_total") == 2);
    CHECK(value_of(e, "fflight_vertices_total") == 1200);
    CHECK(value_of(e, "fflight_received_bytes_total") == 123);
    CHECK(value_of(e, "fflight_sent_bytes_total") == 456);
    CHECK(value_of(e, "fflight_request_seconds_count") == 4);
    CHECK(value_of(e, "fflight_request_seconds_sum") == Approx(0.01).margin(1e-9));

    std::map<std::string, double> snap;
    for (const auto& [k, v] : m.snapshot().values) snap[k] = v;
    CHECK(snap.at("requests_ok") == 2);
    CHECK(snap.at("requests_failed") == 2);
    CHECK(snap.at("jobs") == 2);
    CHECK(snap.at("vertices") == 1200);
    CHECK(snap.at("bytes_in") == 123);
    CHECK(snap.at("bytes_out") == 456);
}

TEST_CASE("metrics: a histogram's buckets are cumulative up to +Inf, which is its count", "[metrics]") {
    histogram h({0.001, 0.01, 0.1});
    for (double v : {0.0005, 0.001, 0.002, 0.05, 0.05, 7.0}) h.observe(v);
    std::string out;
    h.render(out, "fflight_test_seconds", "A histogram under test.");
    const auto e = read_exposition(out);
    REQUIRE(e.families.at("fflight_test_seconds").type == "histogram");
    CHECK(value_of(e, "fflight_test_seconds_bucket", "le=\"0.001\"") == 2);  // le is inclusive
    CHECK(value_of(e, "fflight_test_seconds_bucket", "le=\"0.01\"") == 3);
    CHECK(value_of(e, "fflight_test_seconds_bucket", "le=\"0.1\"") == 5);
    CHECK(value_of(e, "fflight_test_seconds_bucket", "le=\"+Inf\"") == 6);
    CHECK(value_of(e, "fflight_test_seconds_count") == 6);
    CHECK(value_of(e, "fflight_test_seconds_sum") == Approx(7.1035).margin(1e-6));
}
