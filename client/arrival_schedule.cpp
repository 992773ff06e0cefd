// arrival_schedule: the due times of the open loop's jobs.
#include "arrival_schedule.hpp"

#include <cmath>
#include <stdexcept>

namespace fflight::client {

arrival_schedule::arrival_schedule(kind k, double rate, std::uint64_t seed) : kind_(k), rate_(rate), random_(seed) {}

double arrival_schedule::next() {
    if (kind_ == kind::constant) return static_cast<double>(k_++) / rate_;  // k / rate: no drift from a running sum
    // An exponential draw by inversion, of a uniform u in [0, 1) made from 53 random bits (not
    // std::exponential_distribution, whose draws differ between standard libraries: the seed names
    // the same schedule wherever fflight is built).
    const double u = static_cast<double>(random_() >> 11) * 0x1p-53;
    t_ += -std::log1p(-u) / rate_;
    ++k_;
    return t_;
}

arrival_schedule::kind arrival_schedule::parse(const std::string& name) {
    if (name == "constant") return kind::constant;
    if (name == "poisson") return kind::poisson;
    throw std::invalid_argument("'" + name + "' is not constant or poisson");
}

std::string arrival_schedule::name(kind k) { return k == kind::poisson ? "poisson" : "constant"; }

}  // namespace fflight::client
