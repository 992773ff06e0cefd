// fflight bench: load on one server or many (load_generator), reported as
// text or JSON (bench_report).
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>

#include "bench_report.hpp"
#include "command_line.hpp"
#include "commands.hpp"
#include "fflight/benchmark_scene.hpp"
#include "fflight/job_codec.hpp"
#include "job_mix.hpp"
#include "load_generator.hpp"
#include "plot.hpp"
#include "progress.hpp"
#include "rate_sweep.hpp"
#include "report_cmd.hpp"
#include "server_limits.hpp"
#include "tls_client.hpp"

namespace fflight::client {

namespace {

// The load's settings from the command line; the encoding and the format
// into `report`. `mixed`: --vertices or --lights is a list of sizes, drawn by --seed.
load_settings read_settings(const command_line& cl, bench_report& report, bool mixed) {
    load_settings s;
    s.servers = server_address::parse_list(cl.get("--server"));
    s.open_loop = cl.has("--rate") || cl.has("--rate-sweep");  // a sweep sets its steps' rates
    cl.exclusive("--rate", "--concurrency");
    cl.exclusive("--requests", "--duration");
    cl.exclusive("--warmup", "--warmup-requests");
    if (s.open_loop) {
        if (cl.has("--rate")) {
            s.rate = cl.number("--rate");
            if (!(s.rate > 0)) throw usage_error("bench: --rate: '" + cl.get("--rate") + "' is not over zero");
        }
        s.connections = cl.count("--connections", 1);
        try {
            s.arrival = arrival_schedule::parse(cl.get("--arrival"));
        } catch (const std::invalid_argument& e) {
            throw usage_error(std::string("bench: --arrival: ") + e.what());
        }
        if (cl.has("--seed")) s.seed = cl.count("--seed");
    } else {
        // The closed loop keeps one job in flight per connection: --concurrency is its connections.
        if (cl.has("--connections"))
            throw usage_error("bench: --connections is for the open loop (--rate); the closed loop's is --concurrency");
        if (cl.has("--arrival")) throw usage_error("bench: --arrival is for the open loop (--rate)");
        if (cl.has("--seed") && !mixed)
            throw usage_error(
                "bench: --seed is for the open loop (--rate) or mixed jobs (a --vertices or --lights list)");
        if (cl.has("--seed")) s.seed = cl.count("--seed");
        s.connections = cl.count("--concurrency", 1);
    }
    s.duration_s = std::chrono::duration<double>(cl.duration("--duration", true)).count();
    s.warmup_s = std::chrono::duration<double>(cl.duration("--warmup")).count();
    if (cl.has("--warmup-requests")) {
        s.warmup_requests = cl.count("--warmup-requests");
        s.warmup_s = 0;
    }
    if (cl.has("--requests")) s.requests = cl.count("--requests", 1);
    s.timeout = cl.timeout("--timeout");
    s.tls = default_tls();
    s.reconnect_every = cl.count("--reconnect-every");
    if (cl.has("--interval")) s.interval_s = std::chrono::duration<double>(cl.duration("--interval", true)).count();
    report.encoding = cl.get("--encoding");
    report.format = cl.get("--format");
    const std::string &encoding = report.encoding, &format = report.format;
    if (encoding != "json" && encoding != "binary")
        throw usage_error("bench: --encoding: '" + encoding + "' is not json or binary");
    if (format != "float32" && format != "unorm8")
        throw usage_error("bench: --format: '" + format + "' is not float32 or unorm8");
    return s;
}

// --max-p99, --max-latency, --max-error-rate, in that order.
std::vector<threshold> read_thresholds(const command_line& cl) {
    std::vector<threshold> out;
    if (cl.has("--max-p99")) {
        const double limit = cl.number("--max-p99");
        if (!(limit > 0)) throw usage_error("bench: --max-p99: '" + cl.get("--max-p99") + "' is not over zero");
        out.push_back({threshold::kind::latency, 99, limit, "--max-p99"});
    }
    for (const auto& value : cl.all("--max-latency"))  // repeatable, and comma-separated
        for (const auto& th : parse_latency_thresholds(value, "--max-latency")) out.push_back(th);
    if (cl.has("--max-error-rate")) {
        const double limit = cl.number("--max-error-rate");
        if (!(limit >= 0 && limit <= 1))
            throw usage_error("bench: --max-error-rate: '" + cl.get("--max-error-rate") + "' is not in [0, 1]");
        out.push_back({threshold::kind::error_rate, 0, limit, "--max-error-rate"});
    }
    return out;
}

}  // namespace

int bench_command(int argc, char** argv) {
    command_line cl(
        "bench", "[--server a:1,b:2] [--concurrency C | --rate R] [--duration S | --requests N] [options]",
        {{"--server", "HOST:PORT,...", "server(s); connections are spread over them", "127.0.0.1:7878"},
         {"--concurrency", "C", "closed loop: C connections, one job in flight each", "16"},
         {"--rate", "R",
          "open loop: R jobs per second (sent on a 0.25 ms clock, never early), latency from each job's due time", ""},
         {"--connections", "N", "open loop: connections the jobs are spread over", "16"},
         {"--arrival", "constant|poisson",
          "open loop: jobs due every 1/R s, or at exponential gaps of mean 1/R s (Poisson arrivals)", "constant"},
         {"--seed", "N",
          "the seed of poisson's gaps and of mixed jobs' draw (the same seed, the same schedule and mix)", "1"},
         {"--duration", "DURATION", "how long to measure", "10"},
         {"--requests", "N", "measure N jobs (after the warm-up) instead of a duration", ""},
         {"--warmup", "DURATION", "load before measuring, not counted (its errors are reported)", "1"},
         {"--warmup-requests", "N", "warm up by N jobs instead of a duration", ""},
         {"--vertices", "N|N:W,...",
          "vertices per job (the benchmark scene); mixed jobs: sizes with weights, 1000:0.9,1M:0.1", "1000"},
         {"--lights", "L|L:W,...", "lights per job; mixed jobs: counts with weights, 1:0.5,8:0.5", "8"},
         {"--objects", "N",
          "each job a scene: the benchmark mesh cut into N objects (own modelviews and materials, the same "
          "lights; at most 8192)",
          ""},
         {"--encoding", "json|binary", "the wire encoding", "binary"},
         {"--format", "float32|unorm8", "the color format asked for", "float32"},
         {"--timeout", "DURATION", "for answers still due at the end, and to reopen a failed connection", "30"},
         {"--max-p99", "MS", "threshold: exit 3 when the p99 latency is over MS milliseconds", ""},
         {"--max-latency", "P:MS,...",
          "threshold: exit 3 when the latency's percentile P is over MS (99.9:20; repeatable)", ""},
         {"--max-error-rate", "F",
          "threshold: errors up to F of the jobs attempted are tolerated, over it exit 3 (0 to 1)", ""},
         {"--interval", "DURATION",
          "a time series: each interval's jobs/s, failures and latency, a line on stderr (and in --json)", ""},
         {"--rate-sweep", "FROM:TO:STEP",
          "open loop at FROM, FROM+STEP, ... up to TO jobs/s, a step each; prints the table and the knee", ""},
         {"--step-duration", "DURATION", "--rate-sweep: how long each step measures", "5"},
         {"--plot", "FILE.png",
          "a PNG: latency over time (by --interval, else a fiftieth of the run) and by percentile; "
          "for a sweep, latency against throughput",
          ""},
         {"--json", "", "print the report as JSON", ""},
         {"--hdr-out", "FILE",
          "write the latency histograms as an HdrHistogram interval log (ns; fflight report merges them)", ""},
         {"--no-progress", "", "no live progress line (drawn on stderr only when it is a terminal, not with --json)",
          ""},
         {"--reconnect-every", "N",
          "a new connection after every N jobs on one (0: never): with --tls, the handshake's cost in the jobs", "0"},
         token_file_option()});
    cl.add_options(tls_option_specs());
    cl.set_notes(
        "SIGINT or SIGTERM ends a run early: nothing more is sent, the answers due are awaited (up to\n"
        "--timeout), and the report covers what was measured (\"interrupted\" in --json); a second one\n"
        "kills. A server's draining notice (docs/PROTOCOL.md) is no error: bench sends no more on that\n"
        "connection, reopens it once its answers are in, and sends again the jobs the server refused as\n"
        "draining or left unanswered (not computed there); the report counts both (drained, resent).\n"
        "Exit status: 0 when jobs were measured without any error; 1 when nothing was measured, when any\n"
        "job or connection failed (connection_error counts connections refused or lost, at the start too;\n"
        "failures during the warm-up count as well), or when an open loop fell behind its rate (over 1% of\n"
        "its jobs sent more than 50 ms after their due time); each is said on stderr. 2 for a usage error.\n"
        "3 when the run did not fail but a threshold did (--max-p99, --max-latency, --max-error-rate; the\n"
        "latency is the corrected one, from each job's due time): stderr names each, its measured value and\n"
        "its limit, and --json lists them all with pass or fail. A failed run exits 1 even when a threshold\n"
        "failed too (its figures measure no server). --max-error-rate takes the measured jobs' errors from\n"
        "exit 1 and judges them by their share of the jobs attempted (ok jobs and errors); the warm-up's\n"
        "errors still exit 1.\n"
        "Before building the job, bench asks each server's info for its limits and exits 1, with the\n"
        "smallest server's numbers, when --vertices, --lights or the request's size is over one; a server\n"
        "that does not answer info (a token required, an older server) is not checked, with a note.\n"
        "--rate-sweep: the open loop at each rate for --step-duration (the first step after --warmup, each\n"
        "later one after a tenth of its duration, at most --warmup), judged as a run is: its thresholds\n"
        "(none given: no error), not fallen behind, and kept the rate (answers at 90% of it or more). The\n"
        "sweep stops after the first step that fails; the knee is the highest rate that passed. Exit\n"
        "status: 0 when a knee was found, 3 when even the first step failed, 1 when it measured no job.\n"
        "Mixed jobs: --vertices 1000:0.9,1M:0.1 (and --lights likewise) draw each job's size from the\n"
        "weights (normalized; an entry without one weighs 1), seeded by --seed; a job's class is its\n"
        "vertices x lights, each built once, the largest checked against the servers' limits. The report\n"
        "is split by class: jobs, jobs/s, p50/p99/max and errors of each (--json: \"classes\"); errors of\n"
        "no job (a connection that never opened) are in no class. Throughput counts the jobs answered\n"
        "ok (goodput); the errors are counted by code, and the goodput line sets the server's busy\n"
        "answers (refused at once, with retry_after_ms) apart from the other errors.\n");
    if (!cl.parse(argc, argv, 2)) return 0;
    apply_tls_options(cl);
    const std::string token = read_token(cl);
    const std::vector<threshold> thresholds = read_thresholds(cl);
    const std::optional<sweep_plan> sweep = read_sweep(cl);
    const std::string plot = cl.get("--plot");
    if (!plot.empty()) check_plot_path(plot);
    bench_report report;
    const std::vector<weighted_size> vertex_sizes = parse_weighted_sizes(cl.get("--vertices"), "--vertices", 1);
    const std::vector<weighted_size> light_sizes = parse_weighted_sizes(cl.get("--lights"), "--lights", 0);
    const bool mixed = vertex_sizes.size() > 1 || light_sizes.size() > 1;
    report.settings = read_settings(cl, report, mixed);
    if (!plot.empty() && !sweep && report.settings.interval_s == 0) {  // the plot's time series, quietly
        report.settings.interval_s = default_plot_interval(report.settings.duration_s,
                                                           report.settings.requests || report.settings.warmup_requests);
        report.settings.interval_lines = false;
    }
    const job_mix mix(vertex_sizes, light_sizes, report.settings.seed);
    report.vertices = mix.max_vertices();
    report.lights = mix.max_lights();
    if (mixed) report.classes = mix.classes();
    // What the servers would refuse is refused before the job is built (the smallest limit of all;
    // of a mix, its largest sizes).
    const bool binary = report.encoding == "binary";
    const std::uint64_t objects = cl.has("--objects") ? cl.count("--objects", 1) : 0;
    if (objects > decode_limits{}.max_objects) {
        throw usage_error("bench: --objects: at most " + std::to_string(decode_limits{}.max_objects));
    }
    const auto make_job = [objects](std::uint64_t vertices, std::uint64_t lights) {
        return objects ? benchmark_scene_job(vertices, lights, objects) : benchmark_job(vertices, lights);
    };
    const server_limits limits = ask_limits(report.settings.servers, token, report.settings.timeout, "bench");
    const std::string vertices_option = "--vertices " + std::to_string(report.vertices);
    limits.check_vertices(report.vertices, vertices_option);
    limits.check_lights(report.lights, "--lights " + std::to_string(report.lights));
    const auto request_bytes = [&](std::uint64_t vertices) {
        job sample = make_job(vertices, report.lights);
        if (report.format == "unorm8") sample.scene.output.format = color_format::unorm8;
        return request_template::make(sample, binary, token).bytes;
    };
    // A request clearly over the message limit is not built: its size estimated from two small
    // ones (the benchmark scene's numbers take as many digits on average), with 5% to spare.
    constexpr std::uint64_t sample = 4096;
    if (limits.max_message_bytes && report.vertices > 2 * sample) {
        const std::uint64_t small = request_bytes(sample), large = request_bytes(2 * sample);
        const auto estimate =
            static_cast<std::uint64_t>(static_cast<double>(small) + static_cast<double>(large - small) / sample *
                                                                        static_cast<double>(report.vertices - sample));
        if (static_cast<double>(estimate) > 1.05 * static_cast<double>(limits.max_message_bytes->value)) {
            limits.check_message_bytes(estimate, vertices_option + " (about " + std::to_string(estimate) +
                                                     " bytes a request, " + report.encoding + ", estimated from " +
                                                     std::to_string(sample) + " and " + std::to_string(2 * sample) +
                                                     " vertices)");
        }
    }
    // One job and its request per class, built once (the templates point into the jobs).
    std::vector<job> jobs;
    jobs.reserve(mix.classes().size());
    std::vector<request_template> requests;
    for (const job_class& c : mix.classes()) {
        job& j = jobs.emplace_back(make_job(c.vertices, c.lights));
        if (report.format == "unorm8") j.scene.output.format = color_format::unorm8;
        request_template request = request_template::make(j, binary, token);
        limits.check_message_bytes(request.bytes, "--vertices " + std::to_string(c.vertices) + " (" +
                                                      std::to_string(request.bytes) + " bytes a request, " +
                                                      report.encoding + ")");
        requests.push_back(std::move(request));
    }
    const auto class_of = [&mix](std::uint64_t id) { return mix.class_of(id); };
    const bool live = progress_bar::stderr_is_terminal() && !cl.has("--json") && !cl.has("--no-progress");
    if (sweep) return run_sweep(*sweep, report, requests, class_of, thresholds, cl.has("--json"), live, plot);
    std::ofstream hdr_out;  // opened before the run, so that a path it cannot write costs no run
    if (cl.has("--hdr-out")) {
        hdr_out.open(cl.get("--hdr-out"), std::ios::binary);
        if (!hdr_out) throw std::runtime_error("cannot write " + cl.get("--hdr-out") + ": " + std::strerror(errno));
    }
    report.settings.stop_on_signals = true;  // Ctrl-C: the report of what was measured
    load_generator load(report.settings, std::move(requests), class_of);
    // The measurement's start, for fflight report's union of spans (a warm-up by requests not counted).
    report.start_time = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count() +
                        report.settings.warmup_s;
    report.t = load.run(live);
    // No answer in the measured time: no time to divide by (the report prints no rates).
    report.seconds = std::max(load.measured_seconds(), 0.0);
    report.cpu_cores = load.cpu_cores();
    report.verdict = judge(report.t, thresholds);
    if (cl.has("--hdr-out")) {
        write_hlog(hdr_out, to_hlog({report, report.start_time}));
        if (!hdr_out.flush()) throw std::runtime_error("cannot write " + cl.get("--hdr-out"));
    }
    if (cl.has("--json"))
        report.print_json();
    else
        report.print_text();
    if (!plot.empty()) write_run_plot(plot, report);
    for (const auto& reason : report.verdict.reasons) std::cerr << "fflight bench: " << reason << "\n";
    return report.verdict.exit_status;
}

}  // namespace fflight::client
