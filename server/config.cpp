// fflightd's options table: each option's flag, variable, help, how it sets
// its field and how it reads it back (the defaults --help shows are those
// of a default config, never restated by hand).
#include "config.hpp"

#include <cstdlib>
#include <functional>
#include <stdexcept>
#include <type_traits>

#include "fflight/units.hpp"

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
    const char* value_name;  // "" for a switch
    const char* help;
    std::function<void(config&, const std::string&)> set;
    std::function<std::string(const config&)> show;
};

// Whether zero is a value the option can take: a zero timeout closes every
// connection at once, a zero limit admits nothing.
enum class zero { allowed, refused };

bool boolean(const std::string& v, const std::string& name) {
    if (v == "1" || v == "true" || v == "yes" || v == "on") return true;
    if (v == "0" || v == "false" || v == "no" || v == "off") return false;
    throw std::invalid_argument(name + ": '" + v + "' is not true or false");
}

// `field(c)` is the option's member of c (const or not).
template <class Field>
option size_option(const char* flag, const char* env, const char* help, Field field, zero z = zero::refused) {
    return {flag,
            env,
            "SIZE",
            help,
            [=](config& c, const std::string& v) {
                const std::uint64_t n = parse_size(v, flag);
                if (n == 0 && z == zero::refused)
                    throw std::invalid_argument(std::string(flag) + ": must be at least 1");
                field(c) = static_cast<std::remove_reference_t<decltype(field(c))>>(n);
            },
            [=](const config& c) { return format_size(field(c)); }};
}

template <class Field>
option count_option(const char* flag, const char* env, const char* help, Field field, zero z = zero::refused) {
    option o = size_option(flag, env, help, field, z);
    o.value_name = "COUNT";
    return o;
}

template <class Field>
option duration_option(const char* flag, const char* env, const char* help, Field field, zero z = zero::refused) {
    return {flag,
            env,
            "DURATION",
            help,
            [=](config& c, const std::string& v) {
                using type = std::remove_reference_t<decltype(field(c))>;
                const auto d = std::chrono::round<type>(parse_duration(v, flag));
                if (d.count() == 0 && z == zero::refused) {
                    throw std::invalid_argument(std::string(flag) + ": '" + v +
                                                "' is no time at all, which would break every connection: give a "
                                                "positive duration (1.5, 500ms, 30s, 2m)");
                }
                field(c) = d;
            },
            [=](const config& c) {
                return format_duration(std::chrono::duration_cast<std::chrono::microseconds>(field(c)));
            }};
}

template <class Field>
option switch_option(const char* flag, const char* env, const char* help, Field field) {
    return {flag,
            env,
            "",
            help,
            [=](config& c, const std::string& v) { field(c) = boolean(v, flag); },
            [=](const config& c) { return std::string(field(c) ? "on" : "off"); }};
}

std::vector<option> service_options() {
    return {
        switch_option(
            "--stdio", "FFLIGHT_STDIO", "serve JSON requests on stdin/stdout (one per line) instead of TCP",
            [](auto& c) -> auto& { return c.stdio; }),
        {"--listen", "FFLIGHT_LISTEN", "HOST:PORT",
         "where to accept connections (port 0 picks one; PORT-LAST: the first free)",
         [](config& c, const std::string& v) { c.listen = endpoint::parse(v, "--listen"); },
         [](const config& c) {
             return c.listen.to_string() +
                    (c.listen.last_port > c.listen.port ? "-" + std::to_string(c.listen.last_port) : "");
         }},
        {"--metrics-listen", "FFLIGHT_METRICS_LISTEN", "HOST:PORT",
         "HTTP /metrics (Prometheus), /healthz, /readyz; off for none",
         [](config& c, const std::string& v) {
             c.metrics_listen.reset();
             if (!v.empty() && v != "off") c.metrics_listen = endpoint::parse(v, "--metrics-listen");
         },
         [](const config& c) { return c.metrics_listen ? c.metrics_listen->to_string() : std::string("off"); }},
        {"--device", "FFLIGHT_DEVICE", "NAME", "opencl, or reference (the CPU reference path)",
         [](config& c, const std::string& v) {
             if (v != "opencl" && v != "reference") {
                 throw std::invalid_argument("--device: '" + v + "' is not opencl or reference");
             }
             c.device = v;
         },
         [](const config& c) { return c.device; }},
        {"--token-file", "FFLIGHT_TOKEN_FILE", "FILE",
         "a file holding a shared secret every request but health must carry as \"token\"; none by default",
         [](config& c, const std::string& v) {
             try {
                 c.decode.token = std::make_shared<const access_token>(access_token::from_file(v));
                 c.token_file = v;
             } catch (const std::exception& e) {
                 throw std::invalid_argument(std::string("--token-file: ") + e.what());
             }
         },
         [](const config& c) { return c.token_file; }},
        {"--io-threads", "FFLIGHT_IO_THREADS", "COUNT", "threads serving the network; 0: one per core",
         [](config& c, const std::string& v) {
             c.io_threads = static_cast<std::size_t>(parse_size(v, "--io-threads"));
         },
         [](const config& c) { return format_size(c.io_threads); }},
        count_option(
            "--codec-threads", "FFLIGHT_CODEC_THREADS",
            "threads decoding and encoding big messages (see --offload-bytes), off the I/O threads",
            [](auto& c) -> auto& { return c.codec_threads; }),
        switch_option(
            "--log-requests", "FFLIGHT_LOG_REQUESTS", "log one line per request",
            [](auto& c) -> auto& { return c.log_requests; }),
        switch_option(
            "--verbose", "FFLIGHT_VERBOSE", "log debug events too", [](auto& c) -> auto& { return c.verbose; }),
    };
}

std::vector<option> limit_options() {
    return {
        size_option(
            "--max-message-bytes", "FFLIGHT_MAX_MESSAGE_BYTES", "largest request, JSON line or binary frame",
            [](auto& c) -> auto& { return c.max_message_bytes; }),
        size_option(
            "--max-receive-bytes", "FFLIGHT_MAX_RECEIVE_BYTES",
            "bytes of requests being received or waiting for a device, all connections together; beyond, "
            "'busy'",
            [](auto& c) -> auto& { return c.max_receive_bytes; }),
        size_option(
            "--buffer-pool-bytes", "FFLIGHT_BUFFER_POOL_BYTES",
            "freed buffers kept for reuse by later jobs, whose first touch of fresh memory is slow",
            [](auto& c) -> auto& { return c.buffer_pool_bytes; }, zero::allowed),
        count_option(
            "--max-vertices", "FFLIGHT_MAX_VERTICES", "most vertices in one job",
            [](auto& c) -> auto& { return c.decode.max_vertices; }),
        count_option(
            "--max-lights", "FFLIGHT_MAX_LIGHTS", "most lights in one job",
            [](auto& c) -> auto& { return c.decode.max_lights; }),
        count_option(
            "--max-connections", "FFLIGHT_MAX_CONNECTIONS", "most open connections",
            [](auto& c) -> auto& { return c.max_connections; }),
        count_option(
            "--descriptor-reserve", "FFLIGHT_DESCRIPTOR_RESERVE",
            "file descriptors (ulimit -n) kept back from --max-connections for OpenCL, listeners, metrics",
            [](auto& c) -> auto& { return c.descriptor_reserve; }, zero::allowed),
        count_option(
            "--max-in-flight", "FFLIGHT_MAX_IN_FLIGHT", "most requests in flight per connection; reading pauses beyond",
            [](auto& c) -> auto& { return c.max_in_flight; }),
        count_option(
            "--max-queue", "FFLIGHT_MAX_QUEUE", "most jobs waiting for a device; beyond, 'busy'",
            [](auto& c) -> auto& { return c.dispatch.max_queued_jobs; }),
        count_option(
            "--max-pending-vertices", "FFLIGHT_MAX_PENDING_VERTICES", "most vertices queued or running; beyond, 'busy'",
            [](auto& c) -> auto& { return c.dispatch.max_pending_vertices; }),
        count_option(
            "--max-batch", "FFLIGHT_MAX_BATCH", "most jobs batched into one launch (1 disables batching)",
            [](auto& c) -> auto& { return c.dispatch.max_batch_jobs; }),
        count_option(
            "--max-batch-vertices", "FFLIGHT_MAX_BATCH_VERTICES", "most vertices in one batched launch",
            [](auto& c) -> auto& { return c.dispatch.max_batch_vertices; }),
        count_option(
            "--large-job-vertices", "FFLIGHT_LARGE_JOB_VERTICES", "jobs this big run alone, in slices",
            [](auto& c) -> auto& { return c.dispatch.large_job_vertices; }),
        count_option(
            "--slice-vertices", "FFLIGHT_SLICE_VERTICES",
            "a large job's slice: small jobs wait at most about one slice behind it",
            [](auto& c) -> auto& { return c.dispatch.slice_vertices; }),
        // Milliseconds, as the jobs' own deadline_ms; 0: no default deadline.
        {"--default-deadline", "FFLIGHT_DEFAULT_DEADLINE", "MS", "the deadline_ms of jobs that name none (0: none)",
         [](config& c, const std::string& v) {
             const std::uint64_t ms = parse_size(v, "--default-deadline");
             if (ms > static_cast<std::uint64_t>(max_deadline_ms)) {
                 throw std::invalid_argument("--default-deadline: at most " + std::to_string(max_deadline_ms) +
                                             " (milliseconds: an hour)");
             }
             c.default_deadline = std::chrono::milliseconds(ms);
         },
         [](const config& c) { return std::to_string(c.default_deadline.count()); }},
        // Milliseconds of estimated work queued (its vertex-lights over the measured rate); 0: off.
        {"--max-queue-time", "FFLIGHT_MAX_QUEUE_TIME", "MS",
         "most estimated time of the work queued (measured rate); beyond, 'busy' with retry_after_ms (0: off)",
         [](config& c, const std::string& v) {
             const std::uint64_t ms = parse_size(v, "--max-queue-time");
             if (ms > static_cast<std::uint64_t>(max_deadline_ms)) {
                 throw std::invalid_argument("--max-queue-time: at most " + std::to_string(max_deadline_ms) +
                                             " (milliseconds: an hour)");
             }
             c.dispatch.max_queue_time = std::chrono::milliseconds(ms);
         },
         [](const config& c) { return std::to_string(c.dispatch.max_queue_time.count()); }},
        // A count of microseconds, not a duration: a bare number here has always been microseconds.
        {"--max-queue-delay-us", "FFLIGHT_MAX_QUEUE_DELAY_US", "COUNT",
         "how long a small batch may wait to fill, microseconds",
         [](config& c, const std::string& v) {
             c.dispatch.max_queue_delay =
                 std::chrono::microseconds(static_cast<std::int64_t>(parse_size(v, "--max-queue-delay-us")));
         },
         [](const config& c) { return std::to_string(c.dispatch.max_queue_delay.count()); }},
        size_option(
            "--receive-buffer-bytes", "FFLIGHT_RECEIVE_BUFFER_BYTES",
            "a connection's first receive buffer (it grows up to --max-message-bytes)",
            [](auto& c) -> auto& { return c.receive_buffer_bytes; }),
        size_option(
            "--max-id-envelope-bytes", "FFLIGHT_MAX_ID_ENVELOPE_BYTES",
            "how much of an oversized binary frame's envelope is read to name its id in the answer",
            [](auto& c) -> auto& { return c.max_id_envelope_bytes; }, zero::allowed),
        size_option(
            "--offload-bytes", "FFLIGHT_OFFLOAD_BYTES", "requests this big are decoded on the codec threads",
            [](auto& c) -> auto& { return c.offload_bytes; }, zero::allowed),
        count_option(
            "--offload-vertices", "FFLIGHT_OFFLOAD_VERTICES",
            "answers of this many vertices are encoded on the codec threads",
            [](auto& c) -> auto& { return c.offload_vertices; }, zero::allowed),
        size_option(
            "--metrics-max-request-bytes", "FFLIGHT_METRICS_MAX_REQUEST_BYTES",
            "largest HTTP request header (and body) of the metrics endpoint",
            [](auto& c) -> auto& { return c.metrics_max_request_bytes; }),
    };
}

std::vector<option> timeout_options() {
    return {
        duration_option(
            "--read-timeout", "FFLIGHT_READ_TIMEOUT", "for a started message to arrive whole",
            [](auto& c) -> auto& { return c.read_timeout; }),
        duration_option(
            "--idle-timeout", "FFLIGHT_IDLE_TIMEOUT", "before a connection with nothing in flight is closed",
            [](auto& c) -> auto& { return c.idle_timeout; }),
        duration_option(
            "--write-timeout", "FFLIGHT_WRITE_TIMEOUT", "for a client to take a response",
            [](auto& c) -> auto& { return c.write_timeout; }),
        duration_option(
            "--grace-period", "FFLIGHT_GRACE_PERIOD", "to finish accepted jobs on SIGTERM or SIGINT",
            [](auto& c) -> auto& { return c.grace_period; }, zero::allowed),
        duration_option(
            "--finish-timeout", "FFLIGHT_FINISH_TIMEOUT",
            "at the drain's end, for a connection to answer what its client had sent (within the grace "
            "period)",
            [](auto& c) -> auto& { return c.finish_timeout; }, zero::allowed),
        duration_option(
            "--drain-poll", "FFLIGHT_DRAIN_POLL", "how often a drain looks whether every job is answered",
            [](auto& c) -> auto& { return c.drain_poll; }),
        duration_option(
            "--linger-timeout", "FFLIGHT_LINGER_TIMEOUT",
            "reading what a closed connection's client still sends, so it sees the answer, not a reset",
            [](auto& c) -> auto& { return c.linger_timeout; }, zero::allowed),
        duration_option(
            "--refuse-timeout", "FFLIGHT_REFUSE_TIMEOUT",
            "for a connection past --max-connections to take its 'busy' line",
            [](auto& c) -> auto& { return c.refuse_timeout; }),
        duration_option(
            "--accept-retry-delay", "FFLIGHT_ACCEPT_RETRY_DELAY",
            "pause after a failed accept (out of file descriptors)",
            [](auto& c) -> auto& { return c.accept_retry_delay; }),
        duration_option(
            "--metrics-timeout", "FFLIGHT_METRICS_TIMEOUT", "for an HTTP request and its response",
            [](auto& c) -> auto& { return c.metrics_timeout; }),
    };
}

// TLS on the job port (tls_context.cpp checks the files at start).
std::vector<option> tls_options() {
    auto file = [](const char* flag, const char* env, const char* help, std::string config::*field) {
        return option{flag,
                      env,
                      "FILE",
                      help,
                      [field](config& c, const std::string& v) { c.*field = v; },
                      [field](const config& c) { return c.*field; }};
    };
    return {
        file("--tls-cert", "FFLIGHT_TLS_CERT", "PEM certificate (and chain) of the job port: TLS on; needs --tls-key",
             &config::tls_cert),
        file("--tls-key", "FFLIGHT_TLS_KEY", "PEM private key of --tls-cert (mode 0600 or stricter)", &config::tls_key),
        file("--tls-client-ca", "FFLIGHT_TLS_CLIENT_CA",
             "PEM CA certificates: clients must present a certificate they signed (mutual TLS)",
             &config::tls_client_ca),
        {"--tls-allowed-subject", "FFLIGHT_TLS_ALLOWED_SUBJECT", "NAME",
         "with --tls-client-ca: a client certificate's CN or a DNS subjectAltName must be one of these (repeat the "
         "option; the variable takes a comma-separated list); any by default",
         [](config& c, const std::string& v) {
             std::size_t at = 0;
             while (at <= v.size()) {
                 const auto comma = v.find(',', at);
                 const std::string name = v.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
                 if (!name.empty()) c.tls_allowed_subjects.push_back(name);
                 if (comma == std::string::npos) break;
                 at = comma + 1;
             }
         },
         [](const config& c) {
             std::string out;
             for (const auto& n : c.tls_allowed_subjects) out += (out.empty() ? "" : ",") + n;
             return out;
         }},
        {"--tls-min-version", "FFLIGHT_TLS_MIN_VERSION", "VERSION", "the oldest TLS version accepted: 1.2 or 1.3",
         [](config& c, const std::string& v) {
             if (v != "1.2" && v != "1.3")
                 throw std::invalid_argument("--tls-min-version: '" + v + "' is not 1.2 or 1.3");
             c.tls_min_version = v;
         },
         [](const config& c) { return c.tls_min_version; }},
        duration_option(
            "--tls-handshake-timeout", "FFLIGHT_TLS_HANDSHAKE_TIMEOUT",
            "for a client to finish the TLS handshake; closed after",
            [](auto& c) -> auto& { return c.tls_handshake_timeout; }),
    };
}

// The OpenCL engine's (opencl_options): the same variables that
// opencl_options::from_environment reads for the benchmarks and tests.
std::vector<option> opencl_option_list() {
    return {
        {"--opencl-platform", "FFLIGHT_OPENCL_PLATFORM", "NAME",
         "the OpenCL platform: a case-insensitive substring of its name; PoCL when none is given",
         [](config& c, const std::string& v) { c.opencl.platform = v; },
         [](const config& c) { return c.opencl.platform; }},
        {"--devices", "FFLIGHT_DEVICES", "WHICH",
         "OpenCL devices: auto, all, indices (0,1) or a name substring; ':split[=K]' makes sub-devices of K cores",
         [](config& c, const std::string& v) { c.opencl.devices = v; },
         [](const config& c) { return c.opencl.devices; }},
        {"--vector-width", "FFLIGHT_VECTOR_WIDTH", "N",
         "vertices per work-item: 1, 4, 8 or 16; 0 picks twice the device's preferred float width, up to 16",
         [](config& c, const std::string& v) {
             const std::uint64_t n = parse_size(v, "--vector-width");
             if (n != 0 && n != 1 && n != 4 && n != 8 && n != 16)
                 throw std::invalid_argument("--vector-width: '" + v + "' is not 0, 1, 4, 8 or 16");
             c.opencl.vector_width = static_cast<unsigned>(n);
         },
         [](const config& c) { return std::to_string(c.opencl.vector_width); }},
        count_option(
            "--work-group", "FFLIGHT_WORK_GROUP", "work-items per work-group; 0 for the engine's default",
            [](auto& c) -> auto& { return c.opencl.work_group; }, zero::allowed),
        switch_option(
            "--specialize", "FFLIGHT_SPECIALIZE",
            "compile kernel variants for the features batches use (--specialize=off: the generic kernel only)",
            [](auto& c) -> auto& { return c.opencl.specialize; }),
    };
}

const std::vector<option>& options() {
    static const std::vector<option> list = [] {
        std::vector<option> all = service_options();
        for (auto* group : {tls_options, opencl_option_list, limit_options, timeout_options}) {
            for (auto& o : group()) all.push_back(std::move(o));
        }
        return all;
    }();
    return list;
}

const option& find(const std::string& flag) {
    for (const option& o : options()) {
        if (flag == o.flag) return o;
    }
    throw std::invalid_argument("unknown option '" + flag + "' (see --help)");
}

// `text` as lines of at most 120 columns, the later ones indented to `indent`.
std::string wrap(const std::string& text, std::size_t indent) {
    constexpr std::size_t width = 120;
    std::string out, line;
    std::size_t at = 0;
    while (at < text.size()) {
        const std::size_t space = text.find(' ', at + 1);
        const std::string word = text.substr(at, space == std::string::npos ? std::string::npos : space - at);
        if (line.size() + word.size() > width && line.find_first_not_of(' ') != std::string::npos) {
            out += line + "\n";
            const std::size_t first = word.find_first_not_of(' ');
            line = std::string(indent, ' ') + (first == std::string::npos ? "" : word.substr(first));
        } else {
            line += word;
        }
        at = space == std::string::npos ? text.size() : space;
    }
    return out + line + "\n";
}

}  // namespace

config config::parse(int argc, char** argv) {
    config c;
    for (const option& o : options()) {
        if (const char* v = std::getenv(o.env); v && *v) o.set(c, v);
    }
    bool subjects_flagged = false;
    for (int i = 1; i < argc; ++i) {
        std::string arg = argv[i];
        std::string value;
        bool has_value = false;
        if (const auto eq = arg.find('='); eq != std::string::npos && arg.rfind("--", 0) == 0) {
            value = arg.substr(eq + 1);
            arg = arg.substr(0, eq);
            has_value = true;
        }
        const option& match = find(arg);
        // A repeatable option's flags replace the variable's list, as any flag wins over its variable.
        if (arg == "--tls-allowed-subject" && !subjects_flagged) {
            subjects_flagged = true;
            c.tls_allowed_subjects.clear();
        }
        const bool takes_value = *match.value_name != '\0';
        if (takes_value && !has_value) {
            if (i + 1 >= argc) throw std::invalid_argument(arg + " needs a value");
            value = argv[++i];
        } else if (!takes_value && !has_value) {
            value = "true";
        }
        match.set(c, value);
    }
    if (c.max_receive_bytes < c.max_message_bytes) {
        throw std::invalid_argument("--max-receive-bytes (" + std::to_string(c.max_receive_bytes) +
                                    ") is below --max-message-bytes (" + std::to_string(c.max_message_bytes) +
                                    "): a message of the largest size could never be received");
    }
    return c;
}

std::vector<option_description> config::describe() {
    const config defaults;
    std::vector<option_description> out;
    for (const option& o : options()) out.push_back({o.flag, o.env, o.value_name, o.help, o.show(defaults)});
    return out;
}

std::string config::value_of(const config& c, const std::string& flag) { return find(flag).show(c); }

std::string config::help() {
    constexpr std::size_t column = 30;
    std::string h =
        "fflightd: OpenGL fixed-function per-vertex lighting as a service (OpenCL on PoCL).\n\n"
        "usage: fflightd [options]\n\n"
        "Every option can also be set by the environment variable shown; flags win.\n\n";
    for (const option_description& o : describe()) {
        std::string left = "  " + o.flag + (o.value_name.empty() ? "" : " " + o.value_name);
        left.resize(std::max<std::size_t>(left.size() + 1, column), ' ');
        const std::string by_default = o.default_value.empty() || (o.value_name.empty() && o.default_value == "off")
                                           ? ""
                                           : " (default " + o.default_value + ")";
        h += wrap(left + o.help + by_default, column) + std::string(column, ' ') + "[" + o.env + "]\n";
    }
    for (const auto& [flag, what] : {std::pair{"--version", "print the version and exit"}, {"--help", "this text"}}) {
        std::string left = std::string("  ") + flag;
        left.resize(column, ' ');
        h += left + what + "\n";
    }
    h += "\n";
    h += units_help;
    h += "\nPoCL itself reads POCL_DEVICES and POCL_CACHE_DIR.\n\n"
         "Exit status: 0 after --help or --version, at the end of --stdio's input, or once a SIGTERM or\n"
         "SIGINT has drained the server; 1 when it cannot start (devices, warm-up, listening); 2 for a\n"
         "usage error (an unknown option or a value it refuses).\n";
    return h;
}

}  // namespace fflight::server
