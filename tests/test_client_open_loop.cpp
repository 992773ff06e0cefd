// Open-loop latency under a server stalled with SIGSTOP.
#include "client_test_support.hpp"

// The open loop's latency from each job's due time (wrk2's correction of coordinated omission):
// a server stopped with SIGSTOP for 1.5 s shows as 1.5 s of latency.
namespace {

constexpr auto stall = 1500ms;

std::vector<std::string> bench_args(const server_process& s, std::vector<std::string> extra) {
    std::vector<std::string> a = {
        "bench", "--server", s.address().to_string(), "--rate", "100", "--duration", "4", "--warmup", "0", "--timeout",
        "10",    "--json"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
}

// A short run of the same jobs first: the server builds its kernel variants for them (in the
// background, too) before the measured run.
void warm_up(const server_process& s, const std::vector<std::string>& extra) {
    std::vector<std::string> a = bench_args(s, extra);
    a.insert(a.end(), {"--duration", "1.5"});
    const run_result r = run_fflight(a);
    INFO(r);
    REQUIRE(r.status <= 1);
}

double ms_at(const json& report, const char* which, const char* percentile) {
    return report.at(which).at(percentile).get<double>();
}

}  // namespace

TEST_CASE("open-loop latency grows by the time a server stalls", "[client]") {
    const std::vector<std::string> small = {"--vertices", "500"};

    server_process s = server_process::start();
    warm_up(s, small);
    const json steady = bench_json(run_fflight(bench_args(s, small)));
    check_healthy_bench(steady);

    // The jobs keep going out while the server is stopped (they fit in the sockets' buffers),
    // and wait there.
    auto running = std::async(std::launch::async, [&] { return run_fflight(bench_args(s, small)); });
    std::this_thread::sleep_for(1s);
    s.signal(SIGSTOP);
    std::this_thread::sleep_for(stall);
    s.signal(SIGCONT);
    const json stalled = bench_json(running.get());
    check_healthy_bench(stalled);

    INFO("without a stall: " << steady.at("latency_ms").dump() << "\nwith a stall of " << stall.count()
                             << " ms: " << stalled.at("latency_ms").dump()
                             << "\nuncorrected: " << stalled.at("latency_uncorrected_ms").dump());
    CHECK(ms_at(steady, "latency_ms", "max") < 500.0);
    CHECK(ms_at(stalled, "latency_ms", "max") >= 0.8 * static_cast<double>(stall.count()));
    CHECK(ms_at(stalled, "latency_ms", "p99") >= 0.8 * static_cast<double>(stall.count()));
    CHECK(ms_at(stalled, "latency_ms", "p99") >= ms_at(stalled, "latency_uncorrected_ms", "p99"));
    CHECK(stalled.at("jobs") == 400);  // every job due was sent and answered
    CHECK(steady.at("jobs") == 400);
}

TEST_CASE("open-loop latency is corrected for the jobs a stalled server keeps from being sent", "[client]") {
    // A job whose send starts while the server is stopped carries the whole stall in both
    // measures, and the sockets take several MB before a send blocks (up to net.ipv4.tcp_wmem's
    // limit on the client's side and tcp_rmem's on the server's): with jobs of 100k vertices
    // (2.4 MB), a few, against 40 for the top 10% of 400 jobs. The jobs due after those wait in
    // the client, and only the latency from each job's due time sees how long they waited.
    const std::vector<std::string> big = {"--connections", "1",      "--vertices", "100000", "--lights",   "1",
                                          "--format",      "unorm8", "--rate",     "50",     "--duration", "8"};
    server_process s = server_process::start();
    warm_up(s, big);
    // The stall begins once the bench is sending (a few of its jobs answered), not when its
    // process is launched: under a sanitizer a loaded machine takes most of a second to start
    // it, and a stall begun earlier would be partly over before its first job was due.
    const double before = server_jobs(s);
    auto running = std::async(std::launch::async, [&] { return run_fflight(bench_args(s, big)); });
    const auto give_up = std::chrono::steady_clock::now() + 5s;
    while (server_jobs(s) < before + 5.0 && std::chrono::steady_clock::now() < give_up)
        std::this_thread::sleep_for(20ms);
    REQUIRE(server_jobs(s) >= before + 5.0);
    s.signal(SIGSTOP);
    std::this_thread::sleep_for(stall);
    s.signal(SIGCONT);
    const run_result r = running.get();
    INFO(r);
    // The jobs the stopped server kept from being sent went out late: the run says it fell behind.
    CHECK(r.status == 1);
    CHECK(contains(r.err, "fell behind its rate"));
    json report;
    REQUIRE_NOTHROW(report = json::parse(r.out));
    check_healthy_bench(report);

    INFO("corrected: " << report.at("latency_ms").dump()
                       << "\nuncorrected: " << report.at("latency_uncorrected_ms").dump());
    const double stall_ms = static_cast<double>(stall.count());
    CHECK(ms_at(report, "latency_ms", "max") >= 0.8 * stall_ms);
    CHECK(ms_at(report, "latency_ms", "p99") >= 0.8 * stall_ms);
    // The p99s differ only where fewer than 4 jobs fit in the sockets' buffers: a host whose
    // tcp_rmem lets a socket grow to 32 MB holds over a dozen, and both p99s are then the stall.
    CHECK(ms_at(report, "latency_ms", "p99") >= ms_at(report, "latency_uncorrected_ms", "p99"));
    CHECK(ms_at(report, "latency_ms", "p90") > ms_at(report, "latency_uncorrected_ms", "p90"));
    CHECK(ms_at(report, "latency_ms", "mean") > ms_at(report, "latency_uncorrected_ms", "mean"));
    CHECK(report.at("jobs") == 400);
}
