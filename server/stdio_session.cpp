#include "stdio_session.hpp"

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <string>

#include "metrics.hpp"

namespace fflight::server {

int run_stdio(request_handler& handler, const config& c) {
    std::ios::sync_with_stdio(false);
    std::mutex mutex;
    std::condition_variable changed;
    std::size_t in_flight = 0;
    // The same counters as the TCP server's, for the `stats` op.
    metrics counters;
    attach_metrics(counters, handler);
    using clock_type = std::chrono::steady_clock;

    auto write = [&](response&& r, clock_type::time_point received) {
        counters.record(r.op, r.ok, r.code, std::chrono::duration<double>(clock_type::now() - received).count());
        if (r.ok && r.op == op_kind::light) counters.record_job(r.vertices, r.stats);
        const std::string line = encode_json_response(r);
        counters.add_bytes_out(line.size());
        std::lock_guard lock(mutex);
        std::fwrite(line.data(), 1, line.size(), stdout);
        std::fflush(stdout);
        --in_flight;
        changed.notify_all();
    };

    std::string line;
    while (std::getline(std::cin, line)) {
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;  // blank lines between requests
        counters.add_bytes_in(line.size() + 1);
        const auto received = clock_type::now();
        {
            std::unique_lock lock(mutex);
            changed.wait(lock, [&] { return in_flight < c.max_in_flight; });
            ++in_flight;
        }
        if (line.size() > c.max_message_bytes) {
            write(request_handler::failure("null", error(error_code::too_large, "",
                                                         std::to_string(line.size()) + " bytes is over the limit of " +
                                                             std::to_string(c.max_message_bytes))),
                  received);
            continue;
        }
        handler.handle_json(line, false, [&write, received](response&& r) { write(std::move(r), received); });
    }
    std::unique_lock lock(mutex);
    changed.wait(lock, [&] { return in_flight == 0; });
    handler.set_stats_source({});  // `counters` goes out of scope
    return 0;
}

}  // namespace fflight::server
