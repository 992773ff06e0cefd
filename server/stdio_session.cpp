#include "stdio_session.hpp"

#include <condition_variable>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <string>

namespace fflight::server {

int run_stdio(request_handler& handler, const config& c) {
    std::ios::sync_with_stdio(false);
    std::mutex mutex;
    std::condition_variable changed;
    std::size_t in_flight = 0;

    auto write = [&](response&& r) {
        const std::string line = encode_json_response(r);
        std::lock_guard lock(mutex);
        std::fwrite(line.data(), 1, line.size(), stdout);
        std::fflush(stdout);
        --in_flight;
        changed.notify_all();
    };

    std::string line;
    while (std::getline(std::cin, line)) {
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;  // blank lines between requests
        {
            std::unique_lock lock(mutex);
            changed.wait(lock, [&] { return in_flight < c.max_in_flight; });
            ++in_flight;
        }
        if (line.size() > c.max_message_bytes) {
            write(request_handler::failure(
                "null", error(error_code::too_large, "", std::to_string(line.size()) + " bytes is over the limit of " +
                                                             std::to_string(c.max_message_bytes))));
            continue;
        }
        handler.handle_json(line, false, write);
    }
    std::unique_lock lock(mutex);
    changed.wait(lock, [&] { return in_flight == 0; });
    return 0;
}

}  // namespace fflight::server
