#include "config.hpp"

#include <cstdlib>
#include <functional>
#include <map>
#include <stdexcept>

namespace fflight::server {

std::string endpoint::to_string() const {
    return (host.find(':') != std::string::npos ? "[" + host + "]" : host) + ":" + std::to_string(port);
}

endpoint endpoint::parse(const std::string& text, const std::string& option) {
    const auto colon = text.rfind(':');
    if (colon == std::string::npos || colon + 1 == text.size()) {
        throw std::invalid_argument(option + ": expected HOST:PORT, got '" + text + "'");
    }
    endpoint e;
    e.host = text.substr(0, colon);
    if (e.host.size() >= 2 && e.host.front() == '[' && e.host.back() == ']')
        e.host = e.host.substr(1, e.host.size() - 2);
    if (e.host.empty()) e.host = "127.0.0.1";
    const std::string ports = text.substr(colon + 1);
    auto port_of = [&](const std::string& text_port) {
        char* end = nullptr;
        const unsigned long p = std::strtoul(text_port.c_str(), &end, 10);
        if (text_port.empty() || *end != '\0' || p > 65535) {
            throw std::invalid_argument(option + ": '" + text_port + "' is not a port (0-65535)");
        }
        return static_cast<std::uint16_t>(p);
    };
    const auto dash = ports.find('-');
    e.port = port_of(ports.substr(0, dash));
    e.last_port = dash == std::string::npos ? e.port : port_of(ports.substr(dash + 1));
    if (e.last_port < e.port) throw std::invalid_argument(option + ": the range " + ports + " is empty");
    return e;
}

namespace {

struct option {
    const char* flag;
    const char* env;
    bool takes_value;
    const char* help;
    std::function<void(config&, const std::string&)> set;
};

std::uint64_t parse_count(const std::string& v, const std::string& name) {
    char* end = nullptr;
    const unsigned long long n = std::strtoull(v.c_str(), &end, 10);
    std::string rest(end);
    std::uint64_t scale = 1;
    if (rest == "k" || rest == "K")
        scale = 1024;
    else if (rest == "M")
        scale = std::uint64_t{1} << 20;
    else if (rest == "G")
        scale = std::uint64_t{1} << 30;
    else if (!rest.empty() || v.empty() || v[0] == '-') {
        throw std::invalid_argument(name + ": '" + v + "' is not a count (digits, optionally k, M or G)");
    }
    return n * scale;
}

std::size_t positive(const std::string& v, const std::string& name) {
    const auto n = parse_count(v, name);
    if (n == 0) throw std::invalid_argument(name + ": must be at least 1");
    return static_cast<std::size_t>(n);
}

std::chrono::seconds seconds(const std::string& v, const std::string& name) {
    return std::chrono::seconds(static_cast<long>(parse_count(v, name)));
}

bool boolean(const std::string& v, const std::string& name) {
    if (v == "1" || v == "true" || v == "yes" || v == "on") return true;
    if (v == "0" || v == "false" || v == "no" || v == "off") return false;
    throw std::invalid_argument(name + ": '" + v + "' is not true or false");
}

const std::vector<option>& options() {
    static const std::vector<option> list = {
        {"--stdio", "FFLIGHT_STDIO", false, "serve JSON requests on stdin/stdout (one per line) instead of TCP",
         [](config& c, const std::string& v) { c.stdio = boolean(v, "--stdio"); }},
        {"--listen", "FFLIGHT_LISTEN", true,
         "HOST:PORT to accept connections on (default 127.0.0.1:7878; port 0 picks one)",
         [](config& c, const std::string& v) { c.listen = endpoint::parse(v, "--listen"); }},
        {"--metrics-listen", "FFLIGHT_METRICS_LISTEN", true,
         "HOST:PORT for HTTP /metrics (Prometheus), /healthz, /readyz (default off)",
         [](config& c, const std::string& v) {
             if (!v.empty() && v != "off") c.metrics_listen = endpoint::parse(v, "--metrics-listen");
         }},
        {"--device", "FFLIGHT_DEVICE", true, "opencl (default) or reference (the CPU reference path)",
         [](config& c, const std::string& v) {
             if (v != "opencl" && v != "reference") {
                 throw std::invalid_argument("--device: '" + v + "' is not opencl or reference");
             }
             c.device = v;
         }},
        {"--devices", "FFLIGHT_DEVICES", true,
         "OpenCL devices: auto, all, indices (0,1) or a name substring; ':split[=K]' makes sub-devices of K cores",
         [](config& c, const std::string& v) { c.opencl.devices = v; }},
        {"--token-file", "FFLIGHT_TOKEN_FILE", true,
         "a file holding a shared secret every request but health must carry as \"token\" (default none)",
         [](config& c, const std::string& v) {
             try {
                 c.decode.token = std::make_shared<const access_token>(access_token::from_file(v));
                 c.token_file = v;
             } catch (const std::exception& e) {
                 throw std::invalid_argument(std::string("--token-file: ") + e.what());
             }
         }},
        {"--io-threads", "FFLIGHT_IO_THREADS", true, "threads serving the network (default: one per core)",
         [](config& c, const std::string& v) { c.io_threads = positive(v, "--io-threads"); }},
        {"--max-message-bytes", "FFLIGHT_MAX_MESSAGE_BYTES", true,
         "largest request, JSON line or binary frame (default 512M)",
         [](config& c, const std::string& v) { c.max_message_bytes = positive(v, "--max-message-bytes"); }},
        {"--max-receive-bytes", "FFLIGHT_MAX_RECEIVE_BYTES", true,
         "bytes of requests being received or waiting for a device, all connections together; beyond, 'busy' (default "
         "2G)",
         [](config& c, const std::string& v) { c.max_receive_bytes = positive(v, "--max-receive-bytes"); }},
        {"--buffer-pool-bytes", "FFLIGHT_BUFFER_POOL_BYTES", true,
         "freed buffers kept for reuse by later jobs, whose first touch of fresh memory is slow (default 2G)",
         [](config& c, const std::string& v) {
             c.buffer_pool_bytes = static_cast<std::size_t>(parse_count(v, "--buffer-pool-bytes"));
         }},
        {"--max-vertices", "FFLIGHT_MAX_VERTICES", true, "most vertices in one job (default 16M)",
         [](config& c, const std::string& v) { c.decode.max_vertices = positive(v, "--max-vertices"); }},
        {"--max-lights", "FFLIGHT_MAX_LIGHTS", true, "most lights in one job (default 4096)",
         [](config& c, const std::string& v) { c.decode.max_lights = positive(v, "--max-lights"); }},
        {"--max-connections", "FFLIGHT_MAX_CONNECTIONS", true, "most open connections (default 1024)",
         [](config& c, const std::string& v) { c.max_connections = positive(v, "--max-connections"); }},
        {"--max-in-flight", "FFLIGHT_MAX_IN_FLIGHT", true,
         "most requests in flight per connection; reading pauses beyond (default 16)",
         [](config& c, const std::string& v) { c.max_in_flight = positive(v, "--max-in-flight"); }},
        {"--max-queue", "FFLIGHT_MAX_QUEUE", true, "most jobs waiting for a device; beyond, 'busy' (default 1024)",
         [](config& c, const std::string& v) { c.dispatch.max_queued_jobs = positive(v, "--max-queue"); }},
        {"--max-pending-vertices", "FFLIGHT_MAX_PENDING_VERTICES", true,
         "most vertices queued or running; beyond, 'busy' (default 64M)",
         [](config& c, const std::string& v) {
             c.dispatch.max_pending_vertices = positive(v, "--max-pending-vertices");
         }},
        {"--max-batch", "FFLIGHT_MAX_BATCH", true,
         "most jobs batched into one launch (default 64; 1 disables batching)",
         [](config& c, const std::string& v) { c.dispatch.max_batch_jobs = positive(v, "--max-batch"); }},
        {"--max-batch-vertices", "FFLIGHT_MAX_BATCH_VERTICES", true,
         "most vertices in one batched launch (default 256k)",
         [](config& c, const std::string& v) { c.dispatch.max_batch_vertices = positive(v, "--max-batch-vertices"); }},
        {"--large-job-vertices", "FFLIGHT_LARGE_JOB_VERTICES", true, "jobs this big run alone (default 64k)",
         [](config& c, const std::string& v) { c.dispatch.large_job_vertices = positive(v, "--large-job-vertices"); }},
        {"--max-queue-delay-us", "FFLIGHT_MAX_QUEUE_DELAY_US", true,
         "how long a small batch may wait to fill, microseconds (default 100)",
         [](config& c, const std::string& v) {
             c.dispatch.max_queue_delay = std::chrono::microseconds(parse_count(v, "--max-queue-delay-us"));
         }},
        {"--read-timeout", "FFLIGHT_READ_TIMEOUT", true, "seconds for a started message to arrive whole (default 30)",
         [](config& c, const std::string& v) { c.read_timeout = seconds(v, "--read-timeout"); }},
        {"--idle-timeout", "FFLIGHT_IDLE_TIMEOUT", true, "seconds before an idle connection is closed (default 60)",
         [](config& c, const std::string& v) { c.idle_timeout = seconds(v, "--idle-timeout"); }},
        {"--write-timeout", "FFLIGHT_WRITE_TIMEOUT", true, "seconds for a client to take a response (default 30)",
         [](config& c, const std::string& v) { c.write_timeout = seconds(v, "--write-timeout"); }},
        {"--grace-period", "FFLIGHT_GRACE_PERIOD", true, "seconds to finish accepted jobs on SIGTERM (default 30)",
         [](config& c, const std::string& v) { c.grace_period = seconds(v, "--grace-period"); }},
        {"--log-requests", "FFLIGHT_LOG_REQUESTS", false, "log one line per request",
         [](config& c, const std::string& v) { c.log_requests = boolean(v, "--log-requests"); }},
        {"--verbose", "FFLIGHT_VERBOSE", false, "log debug events too",
         [](config& c, const std::string& v) { c.verbose = boolean(v, "--verbose"); }},
    };
    return list;
}

}  // namespace

config config::parse(int argc, char** argv) {
    config c;
    c.opencl = opencl_options::from_environment();
    for (const option& o : options()) {
        if (const char* v = std::getenv(o.env); v && *v) o.set(c, v);
    }
    for (int i = 1; i < argc; ++i) {
        std::string arg = argv[i];
        std::string value;
        bool has_value = false;
        if (const auto eq = arg.find('='); eq != std::string::npos && arg.rfind("--", 0) == 0) {
            value = arg.substr(eq + 1);
            arg = arg.substr(0, eq);
            has_value = true;
        }
        const option* match = nullptr;
        for (const option& o : options()) {
            if (arg == o.flag) match = &o;
        }
        if (!match) throw std::invalid_argument("unknown option '" + arg + "' (see --help)");
        if (match->takes_value && !has_value) {
            if (i + 1 >= argc) throw std::invalid_argument(arg + " needs a value");
            value = argv[++i];
        } else if (!match->takes_value && !has_value) {
            value = "true";
        }
        match->set(c, value);
    }
    if (c.max_receive_bytes < c.max_message_bytes) {
        throw std::invalid_argument("--max-receive-bytes (" + std::to_string(c.max_receive_bytes) +
                                    ") is below --max-message-bytes (" + std::to_string(c.max_message_bytes) +
                                    "): a message of the largest size could never be received");
    }
    return c;
}

std::string config::help() {
    std::string h =
        "fflightd: OpenGL fixed-function per-vertex lighting as a service (OpenCL on PoCL).\n\n"
        "usage: fflightd [options]\n\n"
        "Every option can also be set by the environment variable shown; flags win.\n\n";
    for (const option& o : options()) {
        std::string left = std::string("  ") + o.flag + (o.takes_value ? " VALUE" : "");
        left.resize(std::max<std::size_t>(left.size() + 1, 28), ' ');
        h += left + o.help + "\n" + std::string(28, ' ') + "[" + o.env + "]\n";
    }
    h += "  --help                    this text\n\n"
         "OpenCL: FFLIGHT_OPENCL_PLATFORM (platform name substring), FFLIGHT_VECTOR_WIDTH (1,4,8,16),\n"
         "FFLIGHT_WORK_GROUP; PoCL reads POCL_DEVICES and POCL_CACHE_DIR.\n";
    return h;
}

}  // namespace fflight::server
