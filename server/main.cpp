// fflightd: builds the backend, proves it with a warm-up job, then serves
// the protocol on stdin/stdout (--stdio) or TCP.
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <thread>

#include "backend_factory.hpp"
#include "config.hpp"
#include "fflight/request_handler.hpp"
#include "log.hpp"
#include "server.hpp"
#include "stdio_session.hpp"

using namespace fflight;
using namespace fflight::server;

namespace {

server_info make_info(const config& c, const compute_backend& backend) {
    server_info info;
    info.version = FFLIGHT_VERSION;
    info.device = c.device;
    for (std::size_t d = 0; d < backend.device_count(); ++d) info.devices.push_back(backend.device(d));
    info.limits = {
        {"max_message_bytes", c.max_message_bytes},
        {"max_vertices", c.decode.max_vertices},
        {"max_lights", c.decode.max_lights},
        {"max_connections", c.max_connections},
        {"max_in_flight_per_connection", c.max_in_flight},
        {"max_queued_jobs", c.dispatch.max_queued_jobs},
        {"max_pending_vertices", c.dispatch.max_pending_vertices},
        {"max_batch_jobs", c.dispatch.max_batch_jobs},
        {"max_batch_vertices", c.dispatch.max_batch_vertices},
        {"large_job_vertices", c.dispatch.large_job_vertices},
        {"max_queue_delay_us", static_cast<std::uint64_t>(c.dispatch.max_queue_delay.count())},
        {"read_timeout_s", static_cast<std::uint64_t>(c.read_timeout.count())},
        {"idle_timeout_s", static_cast<std::uint64_t>(c.idle_timeout.count())},
        {"write_timeout_s", static_cast<std::uint64_t>(c.write_timeout.count())},
        {"grace_period_s", static_cast<std::uint64_t>(c.grace_period.count())},
    };
    return info;
}

}  // namespace

int main(int argc, char** argv) {
    for (int i = 1; i < argc; ++i) {
        if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
            std::cout << config::help();
            return 0;
        }
    }
    config c;
    try {
        c = config::parse(argc, argv);
    } catch (const std::exception& e) {
        std::cerr << "fflightd: " << e.what() << "\n";
        return 2;
    }
    if (c.verbose) set_log_level(log_level::debug);

    try {
        const auto started = std::chrono::steady_clock::now();
        auto backend = make_backend(c);
        warm_up(*backend);
        compute_backend& b = *backend;
        std::string devices;
        for (std::size_t d = 0; d < b.device_count(); ++d) devices += (d ? ", " : "") + b.device(d).path;
        const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - started);
        log_info("devices ready in " + std::to_string(ms.count()) + " ms: " + devices);

        const server_info info = make_info(c, b);
        dispatcher d(std::move(backend), c.dispatch);
        request_handler handler(d, c.decode, info);
        handler.set_state(service_state::ready);
        if (c.stdio) return run_stdio(handler, c);
        return run_tcp_server(handler, c);
    } catch (const std::exception& e) {
        log_error(std::string("fflightd: ") + e.what());
        return 1;
    }
}
