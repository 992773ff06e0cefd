// fflightd: builds the backend, proves it with a warm-up job, then serves
// the protocol on stdin/stdout (--stdio) or TCP.
#include <sys/resource.h>
#include <sys/stat.h>

#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <thread>

#include "backend_factory.hpp"
#include "config.hpp"
#include "fflight/host_buffer.hpp"
#include "fflight/request_handler.hpp"
#include "fflight/version.hpp"
#include "log.hpp"
#include "server.hpp"
#include "stdio_session.hpp"
#include "tls_context.hpp"

using namespace fflight;
using namespace fflight::server;

namespace {

std::uint64_t milliseconds(config::duration d) { return static_cast<std::uint64_t>(d.count()); }

server_info make_info(const config& c, const compute_backend& backend) {
    server_info info;
    info.version = std::string(build_version);
    info.device = c.device;
    for (std::size_t d = 0; d < backend.device_count(); ++d) info.devices.push_back(backend.device(d));
    info.limits = {
        {"max_message_bytes", c.max_message_bytes},
        {"max_receive_bytes", c.max_receive_bytes},
        {"buffer_pool_bytes", c.buffer_pool_bytes},
        {"max_vertices", c.decode.max_vertices},
        {"max_lights", c.decode.max_lights},
        {"max_objects", c.decode.max_objects},
        {"max_connections", c.max_connections},
        {"max_in_flight_per_connection", c.max_in_flight},
        {"max_queued_jobs", c.dispatch.max_queued_jobs},
        {"max_pending_vertices", c.dispatch.max_pending_vertices},
        {"max_batch_jobs", c.dispatch.max_batch_jobs},
        {"max_batch_vertices", c.dispatch.max_batch_vertices},
        {"large_job_vertices", c.dispatch.large_job_vertices},
        {"slice_vertices", c.dispatch.slice_vertices},
        {"priority_step_ms", milliseconds(c.dispatch.priority_step)},
        {"default_deadline_ms", static_cast<std::uint64_t>(c.default_deadline.count())},
        {"max_deadline_ms", static_cast<std::uint64_t>(max_deadline_ms)},
        {"max_queue_delay_us", static_cast<std::uint64_t>(c.dispatch.max_queue_delay.count())},
        {"max_queue_time_ms", static_cast<std::uint64_t>(c.dispatch.max_queue_time.count())},
        {"read_timeout_ms", milliseconds(c.read_timeout)},
        {"idle_timeout_ms", milliseconds(c.idle_timeout)},
        {"write_timeout_ms", milliseconds(c.write_timeout)},
        {"grace_period_ms", milliseconds(c.grace_period)},
        {"receive_buffer_bytes", c.receive_buffer_bytes},
        {"max_id_envelope_bytes", c.max_id_envelope_bytes},
        {"offload_bytes", c.offload_bytes},
        {"offload_vertices", c.offload_vertices},
    };
    return info;
}

bool loopback(const std::string& host) { return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0; }

// What a deployment should know about who can reach this server.
void report_access(const config& c) {
    if (!c.token_file.empty()) {
        log_info("requests must carry the token of " + c.token_file + " (health excepted)");
        struct stat st {};
        if (::stat(c.token_file.c_str(), &st) == 0 && (st.st_mode & 077) != 0) {
            char mode[8];
            std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
            log_warn("token file " + c.token_file + " has mode " + mode + ": other users can read it (chmod 600 " +
                     c.token_file + ")");
        }
    }
    if (!c.stdio && !loopback(c.listen.host) && !c.token_file.empty() && !c.tls()) {
        log_warn("listening on " + c.listen.host +
                 " with a token but without TLS (--tls-cert): the token and every job cross the network in the "
                 "clear, where anyone on the path can read and replay them (docs/SECURITY.md)");
    }
    if (c.tls()) {
        log_info(std::string("TLS on the job port (") + c.tls_cert + ", TLS " + c.tls_min_version + " and later" +
                 (c.tls_client_ca.empty() ? "" : ", client certificates from " + c.tls_client_ca + " required") + ")");
    }
    if (!c.stdio && !loopback(c.listen.host) && c.token_file.empty()) {
        log_warn("listening on " + c.listen.host +
                 " without --token-file: anyone who can reach the port can use this server");
    }
}

// Every connection is a file descriptor. Raises the soft limit to the hard
// one, and keeps --max-connections below it (less --descriptor-reserve), so that past the limit a
// client gets the documented `busy` rather than an accept() that fails.
void fit_descriptor_limit(config& c) {
    const auto reserve = static_cast<rlim_t>(c.descriptor_reserve);
    rlimit r{};
    if (::getrlimit(RLIMIT_NOFILE, &r) != 0) return;
    if (r.rlim_cur < r.rlim_max) {
        rlimit raised = r;
        raised.rlim_cur = r.rlim_max;
        if (::setrlimit(RLIMIT_NOFILE, &raised) == 0) r = raised;
    }
    if (r.rlim_cur == RLIM_INFINITY) return;
    const rlim_t usable = r.rlim_cur > 2 * reserve ? r.rlim_cur - reserve : r.rlim_cur / 2;
    if (c.max_connections > usable) {
        log_warn("only " + std::to_string(r.rlim_cur) + " file descriptors (ulimit -n): --max-connections " +
                 std::to_string(c.max_connections) + " lowered to " + std::to_string(usable));
        c.max_connections = static_cast<std::size_t>(usable);
    }
}

}  // namespace

int main(int argc, char** argv) {
    for (int i = 1; i < argc; ++i) {
        const std::string arg = argv[i];
        if (arg == "--help" || arg == "-h") {
            std::cout << config::help();
            return 0;
        }
        if (arg == "--version") {
            std::cout << "fflightd " << build_version << "\n";
            return 0;
        }
    }
    config c;
    try {
        c = config::parse(argc, argv);
        check_tls_options(c);
    } catch (const std::exception& e) {
        std::cerr << "fflightd: " << e.what() << "\n";
        return 2;
    }
    if (c.verbose) set_log_level(log_level::debug);
    if (c.tls() && !c.stdio) {
        // Before the devices: a bad certificate or key is known in a moment.
        try {
            make_tls_context(c);
        } catch (const std::exception& e) {
            std::cerr << "fflightd: " << e.what() << "\n";
            return 1;
        }
    }
    report_access(c);
    if (!c.stdio) fit_descriptor_limit(c);
    host_buffer::set_pool_limit(c.buffer_pool_bytes);

    try {
        const auto started = std::chrono::steady_clock::now();
        auto backend = make_backend(c);
        warm_up(*backend);
        backend->ready();
        compute_backend& b = *backend;
        std::string devices;
        for (std::size_t d = 0; d < b.device_count(); ++d) devices += (d ? ", " : "") + b.device(d).path;
        const auto ms =
            std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - started);
        log_info("devices ready in " + std::to_string(ms.count()) + " ms: " + devices);

        const server_info info = make_info(c, b);
        dispatcher d(std::move(backend), c.dispatch);
        request_handler handler(d, c.decode, info);
        if (c.default_deadline.count() != 0) handler.set_default_deadline(c.default_deadline);
        handler.set_state(service_state::ready);
        if (c.stdio) return run_stdio(handler, c);
        return run_tcp_server(handler, c);
    } catch (const std::exception& e) {
        log_error(std::string("fflightd: ") + e.what());
        return 1;
    }
}
