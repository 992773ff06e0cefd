// The scheduling metrics: queue time by priority (one histogram family,
// labelled priority="high|normal|low") and slices per job, in /metrics.
#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "metrics.hpp"

using namespace fflight;
using namespace fflight::server;

namespace {

// The value of the sample line that starts with `head` ("name{labels}"), or -1.
double sample(const std::string& text, const std::string& head) {
    const std::string key = "\n" + head + " ";
    const auto at = text.find(key);
    if (at == std::string::npos) return -1;
    return std::stod(text.substr(at + key.size(), text.find('\n', at + 1) - at - key.size()));
}

job_stats stats(job_priority p, std::uint64_t queue_us, std::size_t slices) {
    job_stats s;
    s.priority = p;
    s.queue_us = queue_us;
    s.slices = slices;
    s.batch_size = 1;
    return s;
}

}  // namespace

TEST_CASE("metrics: queue time by priority and slices per job", "[metrics][schedule]") {
    const std::vector<job_stats> jobs = {stats(job_priority::high, 200, 1), stats(job_priority::high, 40, 1),
                                         stats(job_priority::normal, 3000, 5), stats(job_priority::normal, 9000, 40)};
    metrics m;
    for (const job_stats& s : jobs) m.record_job(100, s);
    const std::string text = m.prometheus_text();
    CHECK(text.find("# TYPE fflight_priority_queue_seconds histogram\n") != std::string::npos);
    CHECK(text.find("# TYPE fflight_job_slices histogram\n") != std::string::npos);
    const char* names[] = {"high", "normal", "low"};
    for (std::size_t p = 0; p < 3; ++p) {
        INFO(names[p]);
        const std::string label = std::string("priority=\"") + names[p] + "\"";
        std::size_t count = 0;
        double sum = 0;
        for (const job_stats& s : jobs) {
            if (static_cast<std::size_t>(s.priority) != p) continue;
            ++count;
            sum += static_cast<double>(s.queue_us) / 1e6;
        }
        CHECK(sample(text, "fflight_priority_queue_seconds_count{" + label + "}") == static_cast<double>(count));
        CHECK(sample(text, "fflight_priority_queue_seconds_sum{" + label + "}") == Approx(sum));
        CHECK(sample(text, "fflight_priority_queue_seconds_bucket{" + label + ",le=\"+Inf\"}") ==
              static_cast<double>(count));
        for (const auto& [le, bound] : std::vector<std::pair<std::string, double>>{
                 {"5e-05", 5e-5}, {"0.00025", 2.5e-4}, {"0.005", 5e-3}, {"0.01", 1e-2}}) {
            std::size_t below = 0;
            for (const job_stats& s : jobs)
                below += static_cast<std::size_t>(s.priority) == p && static_cast<double>(s.queue_us) / 1e6 <= bound;
            CHECK(sample(text, "fflight_priority_queue_seconds_bucket{" + label + ",le=\"" + le + "\"}") ==
                  static_cast<double>(below));
        }
    }
    for (const double bound : {1.0, 4.0, 8.0, 32.0, 64.0}) {
        std::size_t below = 0;
        for (const job_stats& s : jobs) below += static_cast<double>(s.slices) <= bound;
        const std::string le = std::to_string(static_cast<int>(bound));
        CHECK(sample(text, "fflight_job_slices_bucket{le=\"" + le + "\"}") == static_cast<double>(below));
    }
    CHECK(sample(text, "fflight_job_slices_count") == static_cast<double>(jobs.size()));
    CHECK(sample(text, "fflight_job_slices_sum") == 1 + 1 + 5 + 40);
}
