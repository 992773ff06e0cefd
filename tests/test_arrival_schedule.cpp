// The open loop's schedule without a clock or a server (arrival_schedule.hpp): constant arrivals
// every 1/rate, Poisson ones of exponential gaps with mean 1/rate, the same for the same seed.
// Linked into test_client.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include "arrival_schedule.hpp"

using fflight::client::arrival_schedule;

namespace {

// The due times before `seconds`.
std::vector<double> due_times(arrival_schedule s, double seconds) {
    std::vector<double> t;
    for (double d = s.next(); d < seconds; d = s.next()) t.push_back(d);
    return t;
}

struct gap_stats {
    double mean = 0, cv = 0;  // the coefficient of variation: standard deviation over mean
    double over_mean = 0;     // the share of gaps longer than 1/rate
};

gap_stats gaps_of(const std::vector<double>& t, double rate) {
    std::vector<double> g;
    for (std::size_t i = 1; i < t.size(); ++i) g.push_back(t[i] - t[i - 1]);
    REQUIRE(g.size() > 1);
    double sum = 0, over = 0;
    for (const double x : g) {
        sum += x;
        over += x > 1.0 / rate ? 1 : 0;
    }
    const double n = static_cast<double>(g.size()), mean = sum / n;
    double sq = 0;
    for (const double x : g) sq += (x - mean) * (x - mean);
    return {mean, std::sqrt(sq / (n - 1)) / mean, over / n};
}

}  // namespace

TEST_CASE("arrival schedule: constant arrivals every 1/rate, rate x duration of them", "[client][arrivals]") {
    const double rate = 250, seconds = 8;
    const auto t = due_times(arrival_schedule(arrival_schedule::kind::constant, rate), seconds);
    CHECK(static_cast<double>(t.size()) == rate * seconds);
    CHECK(t.front() == 0.0);
    std::size_t off = 0;  // due times not at k / rate
    for (std::size_t k = 0; k < t.size(); ++k) off += t[k] != static_cast<double>(k) / rate;
    CHECK(off == 0);
    const gap_stats g = gaps_of(t, rate);
    CHECK(g.mean == Approx(1.0 / rate).epsilon(1e-9));
    CHECK(g.cv < 1e-6);
}

TEST_CASE("arrival schedule: poisson arrivals, exponential gaps of mean 1/rate", "[client][arrivals]") {
    const double rate = 1000, seconds = 100;
    const std::uint64_t seed = GENERATE(1, 2, 12345);
    INFO("seed " << seed);
    const auto t = due_times(arrival_schedule(arrival_schedule::kind::poisson, rate, seed), seconds);
    // The count in a duration is Poisson(rate x duration): its standard deviation is the root of its mean.
    const double expected = rate * seconds, n = static_cast<double>(t.size());
    CHECK(std::abs(n - expected) < 5 * std::sqrt(expected));
    CHECK(std::is_sorted(t.begin(), t.end()));
    CHECK(t.front() > 0.0);
    const gap_stats g = gaps_of(t, rate);
    // An exponential's mean is 1/rate and its standard deviation too (CV 1); a gap exceeds the
    // mean with probability 1/e. Bounds of 5 standard errors, and more for the CV.
    CHECK(std::abs(g.mean * rate - 1) < 5 / std::sqrt(n));
    CHECK(std::abs(g.cv - 1) < 0.03);
    const double p = std::exp(-1.0);
    CHECK(std::abs(g.over_mean - p) < 5 * std::sqrt(p * (1 - p) / n));
}

TEST_CASE("arrival schedule: the same seed, the same schedule; another seed, another", "[client][arrivals]") {
    const auto a = due_times(arrival_schedule(arrival_schedule::kind::poisson, 500, 7), 2);
    const auto b = due_times(arrival_schedule(arrival_schedule::kind::poisson, 500, 7), 2);
    const auto c = due_times(arrival_schedule(arrival_schedule::kind::poisson, 500, 8), 2);
    CHECK(a == b);
    CHECK(a != c);
    CHECK(arrival_schedule::parse("constant") == arrival_schedule::kind::constant);
    CHECK(arrival_schedule::parse("poisson") == arrival_schedule::kind::poisson);
    CHECK(arrival_schedule::name(arrival_schedule::kind::poisson) == "poisson");
    CHECK_THROWS_AS(arrival_schedule::parse("uniform"), std::invalid_argument);
}
