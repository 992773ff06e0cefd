// retry_after_ms for the busy answers that are not the job queue's own (the
// dispatcher gives that one): the connection limit and --max-receive-bytes.
// Both free up as the queued work drains (a request's bytes are held until
// its answer is written; busy clients close their connections after their
// answers), so the hint is the queued work's estimated time (the
// dispatcher's queue_seconds()), with a floor: when nothing is queued, what
// holds the budget or the connections (slow senders, idle clients) is not
// something the server can foresee, and a retry at once would only add load.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace fflight::server {

constexpr std::uint64_t receive_retry_floor_ms = 10;      // --max-receive-bytes
constexpr std::uint64_t connection_retry_floor_ms = 100;  // --max-connections (a new connection costs more)
constexpr std::uint64_t max_retry_ms = 3'600'000;         // as the job queue's hint

// The queued work's estimated time in whole ms (rounded up), at least `floor_ms`, at most max_retry_ms.
inline std::uint64_t retry_after_ms(double queue_seconds, std::uint64_t floor_ms) {
    const double ms = std::isnan(queue_seconds) ? 0.0 : std::ceil(std::max(queue_seconds, 0.0) * 1e3 - 1e-6);
    const double bounded = std::clamp(ms, static_cast<double>(floor_ms), static_cast<double>(max_retry_ms));
    return static_cast<std::uint64_t>(bounded);
}

}  // namespace fflight::server
