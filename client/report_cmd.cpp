// fflight report: the logs of fflight bench --hdr-out merged into one
// report, printed as bench prints its own (text, or --json).
#include "report_cmd.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "command_line.hpp"
#include "commands.hpp"

#include <nlohmann/json.hpp>

namespace fflight::client {

namespace {

std::string number(double v) {
    char text[64];
    std::snprintf(text, sizeof text, "%.17g", v);
    return text;
}

std::string counts(const std::map<std::string, std::uint64_t>& m) {
    std::string out;
    for (const auto& [code, n] : m) out += (out.empty() ? "" : " ") + code + "=" + std::to_string(n);
    return out;
}

std::map<std::string, std::uint64_t> parse_counts(const std::string& text) {
    std::map<std::string, std::uint64_t> out;
    std::istringstream in(text);
    std::string item;
    while (in >> item) {
        const std::size_t eq = item.find('=');
        if (eq == std::string::npos) throw std::runtime_error("a bad error count '" + item + "'");
        const std::string n = item.substr(eq + 1);
        if (n.empty() || n.find_first_not_of("0123456789") != std::string::npos)
            throw std::runtime_error("a bad error count '" + item + "'");
        out[item.substr(0, eq)] += std::stoull(n);
    }
    return out;
}

const std::string tags[] = {"corrected", "uncorrected", "send_lateness"};

}  // namespace

hlog to_hlog(const logged_run& run) {
    const bench_report& r = run.report;
    const load_settings& s = r.settings;
    hlog log;
    log.start_time = run.start_time;
    std::string servers;
    for (const auto& a : s.servers) servers += (servers.empty() ? "" : ",") + a.to_string();
    auto& f = log.fields;
    f["unit"] = "ns";
    f["servers"] = servers;
    f["mode"] = s.open_loop ? "open" : "closed";
    f["rate"] = number(s.rate);
    f["arrival"] = arrival_schedule::name(s.arrival);
    f["seed"] = std::to_string(s.seed);
    f["connections"] = std::to_string(s.connections);
    f["warmup_s"] = number(s.warmup_s);
    f["warmup_requests"] = std::to_string(s.warmup_requests);
    f["encoding"] = r.encoding;
    f["format"] = r.format;
    f["vertices"] = std::to_string(r.vertices);
    f["lights"] = std::to_string(r.lights);
    f["classes"] = std::to_string(std::max<std::size_t>(r.classes.size(), 1));  // a mix: its classes
    f["seconds"] = number(r.seconds);
    f["cpu_cores"] = number(r.cpu_cores);
    const tally& t = r.t;
    f["jobs"] = std::to_string(t.jobs);
    f["bytes_out"] = std::to_string(t.bytes_out);
    f["bytes_in"] = std::to_string(t.bytes_in);
    f["errors"] = counts(t.errors);
    f["queue_us_sum"] = number(t.queue_us);
    f["compute_us_sum"] = number(t.compute_us);
    f["batch_sum"] = number(t.batch);
    f["reconnects"] = std::to_string(t.reconnects);
    f["warmup_jobs"] = std::to_string(t.warmup_jobs);
    f["warmup_errors"] = counts(t.warmup_errors);
    f["sent"] = std::to_string(t.sent);
    f["sent_late"] = std::to_string(t.sent_late);
    // With --interval, HdrHistogram's way: a line an interval a tag (its tools add them up), when
    // the intervals hold every measured job; else one line for the run.
    std::uint64_t in_intervals[2] = {};
    for (const auto& pair : t.interval_histograms)
        for (int k = 0; k < 2; ++k) in_intervals[k] += pair[static_cast<std::size_t>(k)].count;
    if (!t.interval_histograms.empty() && t.interval_histograms.size() == t.intervals.size() &&
        in_intervals[0] == t.corrected.count() && in_intervals[1] == t.uncorrected.count()) {
        for (std::size_t i = 0; i < t.intervals.size(); ++i)
            for (std::size_t k = 0; k < 2; ++k)
                log.entries.push_back(
                    {tags[k], t.intervals[i].start_s, t.intervals[i].seconds, t.interval_histograms[i][k]});
    } else {
        log.entries.push_back({tags[0], 0.0, r.seconds, packed_histogram::pack(t.corrected)});
        log.entries.push_back({tags[1], 0.0, r.seconds, packed_histogram::pack(t.uncorrected)});
    }
    log.entries.push_back({tags[2], 0.0, r.seconds, packed_histogram::pack(t.send_lateness)});
    return log;
}

// A run of mixed jobs keeps its per-class figures in no log: merged, its throughput in vertices
// and its split by class would be made up.
[[noreturn]] static void refuse_mix(const std::string& classes) {
    throw std::runtime_error("a run of mixed jobs (" + classes +
                             " classes of vertices x lights): fflight report merges runs of one job size");
}

logged_run from_hlog(const hlog& log) {
    const auto& f = log.fields;
    const auto field = [&](const std::string& key) -> const std::string& {
        const auto it = f.find(key);
        if (it == f.end())
            throw std::runtime_error("not a log of fflight bench --hdr-out: no '#[fflight " + key + ": ...]' line");
        return it->second;
    };
    if (field("unit") != "ns")
        throw std::runtime_error("its values are in '" + field("unit") + "', fflight's in nanoseconds (ns)");
    if (const auto it = f.find("classes"); it != f.end() && it->second != "1") refuse_mix(it->second);
    const auto count = [&](const std::string& key) -> std::uint64_t {
        const std::string& v = field(key);
        std::size_t used = 0;
        unsigned long long n = 0;
        try {
            n = std::stoull(v, &used);
        } catch (const std::logic_error&) {
            used = 0;
        }
        if (v.empty() || v[0] == '-' || used != v.size())
            throw std::runtime_error("'#[fflight " + key + ": " + v + "]' is not a count");
        return n;
    };
    const auto number = [&](const std::string& key) {
        const std::string& v = field(key);
        std::size_t used = 0;
        double x = 0;
        try {
            x = std::stod(v, &used);
        } catch (const std::logic_error&) {
            used = 0;
        }
        if (v.empty() || used != v.size() || !std::isfinite(x))
            throw std::runtime_error("'#[fflight " + key + ": " + v + "]' is not a number");
        return x;
    };
    logged_run run;
    run.start_time = log.start_time;
    bench_report& r = run.report;
    load_settings& s = r.settings;
    s.servers = server_address::parse_list(field("servers"));
    s.open_loop = field("mode") == "open";
    s.rate = number("rate");
    s.arrival = arrival_schedule::parse(field("arrival"));
    s.seed = count("seed");
    s.connections = count("connections");
    s.warmup_s = number("warmup_s");
    s.warmup_requests = count("warmup_requests");
    r.encoding = field("encoding");
    r.format = field("format");
    r.vertices = count("vertices");
    r.lights = count("lights");
    r.seconds = number("seconds");
    r.cpu_cores = number("cpu_cores");
    tally& t = r.t;
    t.jobs = count("jobs");
    t.bytes_out = count("bytes_out");
    t.bytes_in = count("bytes_in");
    t.errors = parse_counts(field("errors"));
    t.queue_us = number("queue_us_sum");
    t.compute_us = number("compute_us_sum");
    t.batch = number("batch_sum");
    t.reconnects = count("reconnects");
    t.warmup_jobs = count("warmup_jobs");
    t.warmup_errors = parse_counts(field("warmup_errors"));
    t.sent = count("sent");
    t.sent_late = count("sent_late");
    histogram* into[] = {&t.corrected, &t.uncorrected, &t.send_lateness};
    bool found[3] = {};
    for (const auto& e : log.entries)  // interval lines of one tag add up to the run's
        for (int i = 0; i < 3; ++i)
            if (e.tag == tags[i]) into[i]->merge(e.h.unpack()), found[i] = true;
    if (!found[0] || !found[1]) throw std::runtime_error("a log without its corrected and uncorrected histograms");
    if (t.corrected.count() != t.jobs)
        throw std::runtime_error("its corrected histogram counts " + std::to_string(t.corrected.count()) +
                                 " jobs, its header " + std::to_string(t.jobs));
    r.verdict = judge(t, {});
    return run;
}

logged_run from_json(const std::string& text) {
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
        throw std::runtime_error(std::string("not a report: ") + e.what());
    }
    if (!j.is_object() || !j.contains("jobs") || !j.contains("latency_ms"))
        throw std::runtime_error("not a report of fflight bench --json");
    const auto number = [&](const nlohmann::json& at, const char* key) {
        const auto it = at.find(key);
        return it == at.end() || !it->is_number() ? 0.0 : it->get<double>();
    };
    const auto count = [&](const nlohmann::json& at, const char* key) {
        const auto it = at.find(key);
        return it == at.end() || !it->is_number_unsigned() ? std::uint64_t{0} : it->get<std::uint64_t>();
    };
    const auto codes = [](const nlohmann::json& at) {
        std::map<std::string, std::uint64_t> out;
        if (at.is_object())
            for (const auto& [code, n] : at.items()) out[code] = n.get<std::uint64_t>();
        return out;
    };
    if (const auto it = j.find("classes"); it != j.end() && it->is_array() && it->size() > 1)
        refuse_mix(std::to_string(it->size()));
    if (!j.contains("histograms") || !j["histograms"].contains("corrected") || !j["histograms"].contains("uncorrected"))
        throw std::runtime_error("a report without its histograms (an older fflight bench?)");
    logged_run run;
    bench_report& r = run.report;
    load_settings& s = r.settings;
    std::string servers;
    for (const auto& a : j.value("servers", nlohmann::json::array()))
        servers += (servers.empty() ? "" : ",") + a.get<std::string>();
    s.servers = server_address::parse_list(servers);
    s.open_loop = j.value("mode", "") == "open";
    s.rate = number(j, "rate");
    if (j.contains("arrival") && j["arrival"].is_string()) s.arrival = arrival_schedule::parse(j["arrival"]);
    if (count(j, "seed")) s.seed = count(j, "seed");
    s.connections = count(j, "connections");
    s.warmup_s = 0;  // not in the report
    r.encoding = j.value("encoding", "");
    r.format = j.value("format", "");
    r.vertices = count(j, "vertices");
    r.lights = count(j, "lights");
    r.seconds = number(j, "seconds");
    r.cpu_cores = number(j, "client_cpu_cores");
    run.start_time = number(j, "start_unix_s");
    tally& t = r.t;
    t.jobs = count(j, "jobs");
    const double n_ok = std::max<double>(1.0, static_cast<double>(t.jobs));
    t.bytes_out = static_cast<std::uint64_t>(std::llround(number(j, "mb_per_s_out") * r.seconds * 1e6));
    t.bytes_in = static_cast<std::uint64_t>(std::llround(number(j, "mb_per_s_in") * r.seconds * 1e6));
    t.errors = codes(j.value("errors", nlohmann::json::object()));
    t.reconnects = count(j, "reconnects");
    t.queue_us = number(j, "server_mean_queue_us") * n_ok;
    t.compute_us = number(j, "server_mean_compute_us") * n_ok;
    t.batch = number(j, "server_mean_batch") * n_ok;
    const nlohmann::json warmup = j.value("warmup", nlohmann::json::object());
    t.warmup_jobs = count(warmup, "jobs");
    t.warmup_errors = codes(warmup.value("errors", nlohmann::json::object()));
    const nlohmann::json late = j.value("send_lateness", nlohmann::json::object());
    t.sent = count(late, "sent");
    t.sent_late = count(late, "sent_late");
    histogram* into[] = {&t.corrected, &t.uncorrected, &t.send_lateness};
    for (int i = 0; i < 3; ++i) {
        const auto it = j["histograms"].find(tags[i]);
        if (it == j["histograms"].end()) continue;
        const packed_histogram p{it->value("hdr", ""), count(*it, "count"), count(*it, "min_ns"), count(*it, "max_ns"),
                                 count(*it, "sum_ns")};
        try {
            *into[i] = p.unpack();
        } catch (const std::exception& e) {
            throw std::runtime_error("histograms." + tags[i] + ": " + e.what());
        }
        if (into[i]->count() != p.count)
            throw std::runtime_error("histograms." + tags[i] + " counts " + std::to_string(into[i]->count()) +
                                     " values, its count says " + std::to_string(p.count));
    }
    if (t.corrected.count() != t.jobs)
        throw std::runtime_error("its corrected histogram counts " + std::to_string(t.corrected.count()) +
                                 " jobs, its jobs " + std::to_string(t.jobs));
    r.verdict = judge(t, {});
    return run;
}

namespace {

// The length of the union of the runs' spans.
double union_seconds(const std::vector<logged_run>& runs) {
    // After the first start: an epoch's seconds plus a run's would round the run's to 0.2 us.
    double first = runs[0].start_time;
    for (const auto& run : runs) first = std::min(first, run.start_time);
    std::vector<std::pair<double, double>> spans;
    for (const auto& run : runs) {
        const double start = run.start_time - first;
        spans.emplace_back(start, start + run.report.seconds);
    }
    std::sort(spans.begin(), spans.end());
    double total = 0, begin = spans[0].first, end = spans[0].second;
    for (const auto& [b, e] : spans) {
        if (b > end) {
            total += end - begin;
            begin = b;
        }
        end = std::max(end, e);
    }
    return total + (end - begin);
}

template <class M>
void add(M& into, const M& from) {
    for (const auto& [k, v] : from) into[k] += v;
}

}  // namespace

bench_report merge_runs(const std::vector<logged_run>& runs, const std::vector<std::string>& names) {
    if (runs.empty()) throw std::runtime_error("no runs to merge");
    bench_report m = runs[0].report;
    m.settings.rate = 0;
    m.settings.connections = 0;
    m.settings.servers.clear();
    m.settings.warmup_requests = 0;
    m.cpu_cores = 0;
    m.t = tally{};
    for (std::size_t i = 0; i < runs.size(); ++i) {
        const bench_report& r = runs[i].report;
        const auto refuse = [&](const std::string& what) {
            throw std::runtime_error(names[i] + ": its " + what + " is not " + names[0] + "'s");
        };
        if (r.settings.open_loop != m.settings.open_loop) refuse("loop (open or closed)");
        if (r.vertices != m.vertices || r.lights != m.lights) refuse("job (vertices, lights)");
        if (r.encoding != m.encoding || r.format != m.format) refuse("encoding or format");
        for (const auto& a : r.settings.servers)
            if (std::find_if(m.settings.servers.begin(), m.settings.servers.end(), [&](const server_address& b) {
                    return b.to_string() == a.to_string();
                }) == m.settings.servers.end())
                m.settings.servers.push_back(a);
        m.settings.rate += r.settings.rate;
        m.settings.connections += r.settings.connections;
        m.settings.warmup_s = std::max(m.settings.warmup_s, r.settings.warmup_s);
        m.settings.warmup_requests += r.settings.warmup_requests;
        m.cpu_cores += r.cpu_cores;
        tally& t = m.t;
        const tally& u = r.t;
        t.corrected.merge(u.corrected);
        t.uncorrected.merge(u.uncorrected);
        t.send_lateness.merge(u.send_lateness);
        t.jobs += u.jobs;
        t.bytes_out += u.bytes_out;
        t.bytes_in += u.bytes_in;
        add(t.errors, u.errors);
        t.queue_us += u.queue_us;
        t.compute_us += u.compute_us;
        t.batch += u.batch;
        t.reconnects += u.reconnects;
        t.warmup_jobs += u.warmup_jobs;
        add(t.warmup_errors, u.warmup_errors);
        t.sent += u.sent;
        t.sent_late += u.sent_late;
    }
    m.seconds = std::max(union_seconds(runs), 1e-9);
    m.verdict = judge(m.t, {});
    return m;
}

int report_command(int argc, char** argv) {
    command_line cl("report", "FILE... [--json]",
                    {{"--json", "", "print the merged report as JSON (as fflight bench --json)", ""}}, 1u << 20);
    cl.set_notes(
        "Merges runs of fflight bench (several machines at once, or one after the other) into one\n"
        "report, printed as bench prints its own. Each FILE is a run's --json report or its --hdr-out\n"
        "log (the log's figures are exact; the report's bytes come from its MB/s). Jobs, bytes, errors\n"
        "and connections are summed; the latency percentiles are the merged histograms' (not averages);\n"
        "the measured seconds are the length of the union of the runs' spans, so runs at once give the\n"
        "sum of their rates. The runs must have the same loop (open or closed) and job. The exit status\n"
        "is the merged run's verdict without thresholds (1 when any run had an error), 2 for a usage\n"
        "error, 1 for a file that is neither (or a report without its histograms), naming it.\n");
    if (!cl.parse(argc, argv, 2)) return 0;
    const std::vector<std::string>& files = cl.positional();
    if (files.empty()) throw usage_error("report: no FILE given (the logs of fflight bench --hdr-out)");
    std::vector<logged_run> runs;
    for (const auto& name : files) {
        std::ifstream in(name, std::ios::binary);
        if (!in) throw std::runtime_error("cannot read " + name + ": " + std::strerror(errno));
        try {
            if (in.peek() == '{') {
                std::stringstream text;
                text << in.rdbuf();
                runs.push_back(from_json(text.str()));
            } else {
                runs.push_back(from_hlog(read_hlog(in)));
            }
        } catch (const std::exception& e) {
            throw std::runtime_error(name + ": " + e.what());
        }
    }
    const bench_report merged = merge_runs(runs, files);
    if (cl.has("--json"))
        merged.print_json();
    else
        merged.print_text();
    for (const auto& reason : merged.verdict.reasons) std::cerr << "fflight report: " << reason << "\n";
    return merged.verdict.exit_status;
}

}  // namespace fflight::client
