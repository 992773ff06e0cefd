// How fast a device lights, for the dispatcher's overload decision: an
// exponentially weighted moving average of the vertex-lights per second of
// its launches, each launch weighted by its duration (a second of launches
// moves the estimate 1 - 1/e of the way to their rate when tau is 1 s), so a
// thousand 1 ms launches count as much as one of 1 s.
#pragma once

#include <chrono>
#include <cmath>
#include <cstddef>

namespace fflight {

class throughput_estimate {
  public:
    explicit throughput_estimate(double initial_per_second, std::chrono::duration<double> tau = std::chrono::seconds(1))
        : rate_(initial_per_second > 0 ? initial_per_second : 1.0), tau_(tau.count() > 0 ? tau.count() : 1.0) {}

    // A launch did `work` vertex-lights in `seconds`.
    void observe(double work, double seconds) {
        if (!(seconds > 0) || !(work > 0) || !std::isfinite(work / seconds)) return;
        const double weight = 1.0 - std::exp(-seconds / tau_);
        rate_ += weight * (work / seconds - rate_);
    }

    double per_second() const { return rate_; }

    // How long `work` vertex-lights take on `devices` devices working side by side.
    double seconds_for(double work, std::size_t devices) const {
        return work / (rate_ * static_cast<double>(devices == 0 ? 1 : devices));
    }

  private:
    double rate_;
    double tau_;
};

}  // namespace fflight
