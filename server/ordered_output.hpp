// `fflightd --stdio`'s answers, written to standard output in the order of
// their requests: an answer that completes early waits for those before it.
// Numbers the requests as they are read, at most max_in_flight ahead of the
// oldest unwritten answer. Thread-safe: answers come from the job threads.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>

#include "fflight/protocol.hpp"
#include "metrics.hpp"

namespace fflight::server {

class ordered_output {
  public:
    ordered_output(metrics& counters, std::size_t max_in_flight) : counters_(counters), max_(max_in_flight) {}

    // Waits for room (--max-in-flight), then numbers the next request.
    std::uint64_t admit();
    // The answer to request `seq`, read at `received`: recorded, encoded, and
    // written with those after it that were waiting for it.
    void answer(std::uint64_t seq, wire_encoding encoding, response&& r,
                std::chrono::steady_clock::time_point received);
    // Returns once every numbered request is answered.
    void wait_until_done();

  private:
    metrics& counters_;
    const std::size_t max_;
    std::mutex mutex_;
    std::condition_variable changed_;
    std::uint64_t next_ = 0, written_ = 0;        // requests numbered, answers written
    std::map<std::uint64_t, std::string> ready_;  // answers waiting for the ones before them
};

}  // namespace fflight::server
