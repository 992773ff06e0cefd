// The client's encoder of fflight bench's report (report_codec.hpp): the
// struct's fields under their keys, written by nlohmann-json as the small
// objects of the protocol are.
#include <string>

#include <nlohmann/json.hpp>

#include "fflight/report_codec.hpp"

namespace fflight {

namespace {

nlohmann::json latency_json(const latency_summary& x) {
    return {{"min", x.min},   {"p50", x.p50}, {"p90", x.p90},  {"p99", x.p99},
            {"p999", x.p999}, {"max", x.max}, {"mean", x.mean}};
}

nlohmann::json counts_json(const std::map<std::string, std::uint64_t>& counts) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& [code, n] : counts) j[code] = n;
    return j;
}

nlohmann::json thresholds_json(const std::vector<threshold_summary>& thresholds) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& t : thresholds)
        j.push_back(
            {{"name", t.name}, {"unit", t.unit}, {"limit", t.limit}, {"measured", t.measured}, {"passed", t.passed}});
    return j;
}

nlohmann::json intervals_json(const std::vector<bench_interval>& intervals) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& i : intervals)
        j.push_back({{"start_s", i.start_s},
                     {"seconds", i.seconds},
                     {"jobs", i.jobs},
                     {"errors", i.errors},
                     {"jobs_per_s", i.jobs_per_s},
                     {"p50_ms", i.p50_ms},
                     {"p99_ms", i.p99_ms},
                     {"max_ms", i.max_ms}});
    return j;
}

nlohmann::json classes_json(const std::vector<bench_class_summary>& classes) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& c : classes)
        j.push_back({{"vertices", c.vertices},
                     {"lights", c.lights},
                     {"weight", c.weight},
                     {"jobs", c.jobs},
                     {"jobs_per_s", c.jobs_per_s},
                     {"p50_ms", c.p50_ms},
                     {"p99_ms", c.p99_ms},
                     {"max_ms", c.max_ms},
                     {"errors", counts_json(c.errors)}});
    return j;
}

nlohmann::json histograms_json(const std::map<std::string, histogram_summary>& histograms) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& [tag, h] : histograms)
        j[tag] = {{"hdr", h.hdr}, {"count", h.count}, {"min_ns", h.min_ns}, {"max_ns", h.max_ns}, {"sum_ns", h.sum_ns}};
    return j;
}

}  // namespace

std::string encode_bench_report(const bench_summary& r) {
    const bool seeded = r.arrival == "poisson" || r.classes.size() > 1;  // poisson's gaps, a mix's draw
    const nlohmann::json report = {{"servers", r.servers},
                                   {"mode", r.open_loop ? "open" : "closed"},
                                   {"rate", r.rate},
                                   {"connections", r.connections},
                                   {"encoding", r.encoding},
                                   {"format", r.format},
                                   {"vertices", r.vertices},
                                   {"lights", r.lights},
                                   {"seconds", r.seconds},
                                   {"jobs", r.jobs},
                                   {"jobs_per_s", r.jobs_per_s},
                                   {"vertices_per_s", r.vertices_per_s},
                                   {"vertex_lights_per_s", r.vertex_lights_per_s},
                                   {"mb_per_s_out", r.mb_per_s_out},
                                   {"mb_per_s_in", r.mb_per_s_in},
                                   {"latency_ms", latency_json(r.latency_ms)},
                                   {"latency_uncorrected_ms", latency_json(r.latency_uncorrected_ms)},
                                   {"errors", counts_json(r.errors)},
                                   {"reconnects", r.reconnects},
                                   {"drained", r.drained},
                                   {"resent", r.resent},
                                   {"interrupted", r.interrupted},
                                   {"server_mean_queue_us", r.server_mean_queue_us},
                                   {"server_mean_compute_us", r.server_mean_compute_us},
                                   {"server_mean_batch", r.server_mean_batch},
                                   {"client_cpu_cores", r.client_cpu_cores},
                                   {"arrival", r.arrival.empty() ? nlohmann::json() : nlohmann::json(r.arrival)},
                                   {"seed", seeded ? nlohmann::json(r.seed) : nlohmann::json()},
                                   {"warmup", {{"jobs", r.warmup_jobs}, {"errors", counts_json(r.warmup_errors)}}},
                                   {"send_lateness",
                                    {{"late_after_ms", r.late_after_ms},
                                     {"sent", r.sent},
                                     {"sent_late", r.sent_late},
                                     {"p99_ms", r.send_lateness_p99_ms},
                                     {"max_ms", r.send_lateness_max_ms}}},
                                   {"fell_behind", r.fell_behind},
                                   {"thresholds", thresholds_json(r.thresholds)},
                                   {"intervals", intervals_json(r.intervals)},
                                   {"classes", classes_json(r.classes)},
                                   {"verdict", {{"exit_status", r.exit_status}, {"reasons", r.reasons}}},
                                   {"start_unix_s", r.start_unix_s},
                                   {"histograms", histograms_json(r.histograms)}};
    return report.dump(2);
}

}  // namespace fflight
