// The open loop's schedule (--arrival): when each job is due, in seconds
// after the start. Constant: job k at k / rate. Poisson: exponential gaps of
// mean 1 / rate between jobs, drawn from a generator seeded by --seed, so a
// run's schedule is the same each time (k6's and vegeta's "poisson"
// arrivals: bursts and lulls a steady clock never makes). Pure and without a
// clock, so a test can read a schedule whole.
#pragma once

#include <cstdint>
#include <random>
#include <string>

namespace fflight::client {

class arrival_schedule {
  public:
    enum class kind { constant, poisson };
    static constexpr std::uint64_t default_seed = 1;

    arrival_schedule(kind k, double rate, std::uint64_t seed = default_seed);

    // The due time of the next job, in seconds after the start; never less than the previous one.
    double next();

    // "constant" or "poisson"; parse throws std::invalid_argument on anything else.
    static kind parse(const std::string& name);
    static std::string name(kind k);

  private:
    kind kind_;
    double rate_;
    std::mt19937_64 random_;
    std::uint64_t k_ = 0;
    double t_ = 0;
};

}  // namespace fflight::client
