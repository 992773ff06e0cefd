// fflight bench against real fflightd servers: closed loop, open loop, both encodings, two
// servers, reconnecting past a killed server, tokens, thresholds, arrivals and intervals.
#include "client_test_support.hpp"

TEST_CASE("fflight bench against a healthy server: no errors, ordered percentiles", "[client]") {
    server_process s = server_process::start();
    const std::string server = s.address().to_string();
    const std::vector<std::string> closed = {"bench", "--server",      server, "--duration", "2",   "--warmup",
                                             "0.5",   "--concurrency", "8",    "--vertices", "500", "--timeout",
                                             "10",    "--json"};

    SECTION("closed loop, binary") {
        const json report = bench_json(run_fflight(closed));
        check_healthy_bench(report);
        CHECK(report.at("mode") == "closed");
        CHECK(report.at("encoding") == "binary");
        CHECK(report.at("connections") == 8);
        CHECK(report.at("seconds").get<double>() == Approx(2.0).epsilon(0.25));
    }
    SECTION("closed loop, JSON") {
        auto args = closed;
        args.insert(args.end(), {"--encoding", "json"});
        const json report = bench_json(run_fflight(args));
        check_healthy_bench(report);
        CHECK(report.at("encoding") == "json");
    }
    SECTION("closed loop, a number of requests") {
        const json report =
            bench_json(run_fflight({"bench", "--server", server, "--requests", "200", "--warmup", "0", "--concurrency",
                                    "4", "--vertices", "200", "--timeout", "10", "--json"}));
        check_healthy_bench(report);
        CHECK(report.at("jobs") == 200);
    }
    SECTION("open loop at 200 jobs/s") {
        const json report =
            open_loop_json(run_fflight({"bench", "--server", server, "--rate", "200", "--duration", "2", "--warmup",
                                        "0.5", "--vertices", "500", "--timeout", "10", "--json"}));
        check_healthy_bench(report);
        CHECK(report.at("mode") == "open");
        CHECK(report.at("rate") == 200.0);
        const auto jobs = report.at("jobs").get<std::uint64_t>();
        CHECK(jobs >= 398);
        CHECK(jobs <= 402);
        // The rate is the count above; jobs/s divides it by the time until the last answer, which
        // a busy machine (a cold PoCL cache compiling beside this test) stretches: never faster than
        // offered, and not slower than half.
        const double rate = report.at("jobs_per_s").get<double>();
        CHECK(rate <= 200.0 * 1.02);
        CHECK(rate >= 100.0);
    }
    SECTION("the text report") {
        const run_result r = run_fflight({"bench", "--server", server, "--duration", "1", "--warmup", "0.2",
                                          "--concurrency", "2", "--vertices", "200", "--timeout", "10"});
        INFO(r);
        CHECK(r.status == 0);
        CHECK(contains(r.out, "0 errors"));
        CHECK(contains(r.out, "throughput:"));
        CHECK(contains(r.out, "goodput: "));
        CHECK(contains(r.out, "; 0 busy, 0 other errors"));
        CHECK(contains(r.out, "p99"));
    }
}

TEST_CASE("fflight bench --requests N measures N jobs after the warm-up", "[client][bench_requests]") {
    server_process s = server_process::start();
    const std::string server = s.address().to_string();
    const double before = server_jobs(s);
    SECTION("the default warm-up, by time") {
        const std::uint64_t n = 50;
        const json report = bench_json(run_fflight({"bench", "--server", server, "--requests", std::to_string(n),
                                                    "--concurrency", "2", "--vertices", "200", "--json"}));
        check_healthy_bench(report);
        CHECK(report.at("jobs") == n);
        CHECK(server_jobs(s) - before > static_cast<double>(n));  // the warm-up's jobs too
    }
    SECTION("a warm-up by a count") {
        const std::uint64_t warmup = 30, n = 40;
        const json report =
            bench_json(run_fflight({"bench", "--server", server, "--requests", std::to_string(n), "--warmup-requests",
                                    std::to_string(warmup), "--concurrency", "3", "--vertices", "200", "--json"}));
        check_healthy_bench(report);
        CHECK(report.at("jobs") == n);
        CHECK(server_jobs(s) - before == static_cast<double>(warmup + n));
    }
    SECTION("a warm-up by a count before an open loop's duration") {
        const std::uint64_t warmup = 20;
        const double rate = 200, seconds = 1;
        const json report =
            open_loop_json(run_fflight({"bench", "--server", server, "--rate", "200", "--duration", "1",
                                        "--warmup-requests", std::to_string(warmup), "--vertices", "200", "--json"}));
        check_healthy_bench(report);
        const double jobs = report.at("jobs").get<double>();
        CHECK(jobs >= rate * seconds - 2);
        CHECK(jobs <= rate * seconds + 2);
        CHECK(server_jobs(s) - before == Approx(jobs + warmup).margin(2));
    }
}

TEST_CASE("fflight bench counts the connections it cannot open as connection_error, and fails",
          "[client][bench_connect]") {
    const std::string nowhere = "127.0.0.1:" + std::to_string(free_port());
    SECTION("no server at all") {
        for (const std::string mode : {"closed", "open"}) {
            std::vector<std::string> args = {"bench", "--server", nowhere, "--duration",
                                             "1",     "--warmup", "0",     "--json"};
            const int connections = 3;
            if (mode == "closed")
                args.insert(args.end(), {"--concurrency", std::to_string(connections)});
            else
                args.insert(args.end(), {"--rate", "100", "--connections", std::to_string(connections)});
            const run_result r = run_fflight(args, 30s);
            INFO(r);
            CHECK(r.status == 1);
            CHECK(contains(r.err, "no job was measured"));
            CHECK(contains(r.err, "connection_error"));
            json report;
            REQUIRE_NOTHROW(report = json::parse(r.out));
            CHECK(report.at("jobs") == 0);
            // One per connection; the open loop's first jobs, due before the connections failed, too.
            const int errors = report.at("errors").value("connection_error", 0);
            if (mode == "closed")
                CHECK(errors == connections);
            else
                CHECK(errors >= connections);
        }
    }
    SECTION("one of two servers down") {
        server_process s = server_process::start();
        const int concurrency = 4;
        const run_result r =
            run_fflight({"bench", "--server", s.address().to_string() + "," + nowhere, "--duration", "1", "--warmup",
                         "0.2", "--concurrency", std::to_string(concurrency), "--vertices", "200", "--timeout", "10"},
                        30s);
        INFO(r);
        CHECK(r.status == 1);
        CHECK_FALSE(contains(r.out, " 0 errors"));
        // Connections alternate over the servers: half of them go to the dead one.
        CHECK(contains(r.out, "connection_error: " + std::to_string(concurrency / 2)));
        CHECK(contains(r.err, "connection_error " + std::to_string(concurrency / 2)));
        CHECK(contains(r.err, "connect " + nowhere));
    }
}

TEST_CASE("fflight bench ends with its last answer, not idling to the next second", "[client][bench_prompt]") {
    // The progress timer ticked each whole second from the start and the run waited for it: every
    // run lasted at least a second. 20 jobs take some milliseconds; the best of three runs, process
    // start included, well under a second leaves a loaded machine plenty of room.
    server_process s = server_process::start();
    auto best = std::chrono::steady_clock::duration::max();
    for (int run = 0; run < 3; ++run) {
        const auto start = std::chrono::steady_clock::now();
        const run_result r = run_fflight({"bench", "--server", s.address().to_string(), "--requests", "20", "--warmup",
                                          "0", "--concurrency", "2", "--vertices", "200", "--json"});
        best = std::min(best, std::chrono::steady_clock::now() - start);
        check_healthy_bench(bench_json(r));
    }
    INFO("the best of three runs took " << std::chrono::duration<double>(best).count() << " s");
    CHECK(best < 900ms);
}

TEST_CASE("fflight bench and verify name a server that does not speak fflight's protocol", "[client][not_fflight]") {
    http_400_listener http;
    const std::string said = http.address() + " does not speak fflight's protocol";
    SECTION("bench") {
        const run_result r = run_fflight({"bench", "--server", http.address(), "--requests", "5", "--warmup", "0",
                                          "--concurrency", "1", "--vertices", "100", "--timeout", "20", "--json"},
                                         60s);
        INFO(r);
        CHECK_FALSE(r.timed_out);
        CHECK(r.status == 1);
        CHECK(contains(r.err, said));
        CHECK(contains(r.err, "HTTP/1.1 400 Bad Request"));
        json report;
        REQUIRE_NOTHROW(report = json::parse(r.out));
        CHECK(report.at("jobs") == 0);
        CHECK(report.at("errors").value("unreadable_response", 0) >= 1);
    }
    SECTION("verify") {
        const run_result r = run_fflight(
            {"verify", "--server", http.address(), "--jobs", "1", "--vertices", "100", "--encoding", "json"}, 60s);
        INFO(r);
        CHECK(r.status == 1);
        CHECK(contains(r.err, said));
        CHECK(contains(r.err, "HTTP/1.1 400 Bad Request"));
    }
}

TEST_CASE("fflight bench prints the server's message with its error codes", "[client][bench_messages]") {
    temp_dir dir("fflight_client");
    const std::string token_file = dir.file("token");
    write_file(token_file, "bench-token-0123456789abcdef\n");
    server_process s = server_process::start({"--token-file", token_file});
    const run_result r = run_fflight({"bench", "--server", s.address().to_string(), "--requests", "10", "--warmup", "0",
                                      "--concurrency", "2", "--vertices", "100", "--timeout", "10"});
    INFO(r);
    CHECK(r.status == 1);
    CHECK(contains(r.err, "unauthorized 10: token: this server requires a token"));
}

// The verdict in the JSON report is the one stderr says and the exit status is.
void check_verdict_as_said(const run_result& r, const json& report) {
    INFO(r);
    INFO(report.dump(2));
    const json& verdict = report.at("verdict");
    CHECK(verdict.at("exit_status") == r.status);
    CHECK(verdict.at("reasons").empty() == (r.status == 0));
    for (const auto& reason : verdict.at("reasons"))
        CHECK(contains(r.err, "fflight bench: " + reason.get<std::string>()));
    const json& late = report.at("send_lateness");
    CHECK(late.at("late_after_ms") == 50.0);
    CHECK(late.at("sent_late").get<std::uint64_t>() <= late.at("sent").get<std::uint64_t>());
    CHECK(late.at("p99_ms").get<double>() <= late.at("max_ms").get<double>());
    CHECK(report.at("fell_behind") ==
          (late.at("sent_late").get<std::uint64_t>() * 100 > late.at("sent").get<std::uint64_t>()));
    CHECK(report.at("fell_behind") == contains(r.err, "fell behind its rate"));
}

TEST_CASE("fflight bench --json carries the warm-up's errors, the send lateness and the verdict",
          "[client][bench_json]") {
    temp_dir dir("fflight_client");
    const std::string token_file = dir.file("token");
    write_file(token_file, "bench-token-0123456789abcdef\n");
    server_process s = server_process::start({"--token-file", token_file});
    const std::uint64_t warmup = 10, requests = 40;
    const std::vector<std::string> args = {"bench",
                                           "--server",
                                           s.address().to_string(),
                                           "--rate",
                                           "200",
                                           "--requests",
                                           std::to_string(requests),
                                           "--warmup-requests",
                                           std::to_string(warmup),
                                           "--vertices",
                                           "100",
                                           "--timeout",
                                           "10"};
    SECTION("without the token: every job refused, in the warm-up too") {
        auto with_json = args;
        with_json.push_back("--json");
        const run_result r = run_fflight(with_json);
        INFO(r);
        CHECK(r.status == 1);
        json report;
        REQUIRE_NOTHROW(report = json::parse(r.out));
        check_verdict_as_said(r, report);
        CHECK(report.at("warmup").at("jobs") == 0);
        CHECK(report.at("warmup").at("errors").size() == 1);
        CHECK(report.at("warmup").at("errors").value("unauthorized", 0) == warmup);
        CHECK(report.at("errors").value("unauthorized", 0) == requests);
        CHECK(report.at("send_lateness").at("sent") == requests);
        bool says_warmup = false;
        for (const auto& reason : report.at("verdict").at("reasons"))
            says_warmup |= contains(reason.get<std::string>(), "errors during the warm-up");
        CHECK(says_warmup);
        CHECK(report.at("arrival") == "constant");
        CHECK(report.at("thresholds").empty());

        // The text report of the same load says the same counts.
        const run_result text = run_fflight(args);
        INFO(text);
        CHECK(text.status == 1);
        CHECK(contains(text.out, "warm-up (not measured): 0 jobs, " + std::to_string(warmup) + " errors"));
        CHECK(contains(text.out, "unauthorized: " + std::to_string(warmup)));
        CHECK(contains(text.out, " of " + std::to_string(requests) + " jobs, send lateness p99"));
    }
    SECTION("with the token: the warm-up's jobs counted, no reasons when it exits 0") {
        auto with = args;
        with.insert(with.end(), {"--token-file", token_file, "--json"});
        const run_result r = run_fflight(with);
        const json report = open_loop_json(r);
        check_verdict_as_said(r, report);
        CHECK(report.at("warmup").at("jobs") == warmup);
        CHECK(report.at("warmup").at("errors").empty());
        CHECK(report.at("send_lateness").at("sent") == requests);
        CHECK(report.at("jobs") == requests);
    }
}

TEST_CASE("fflight bench thresholds: met exits 0, failed exits 3 naming it, both listed in --json",
          "[client][bench_thresholds]") {
    server_process s = server_process::start();
    const std::vector<std::string> args = {"bench",
                                           "--server",
                                           s.address().to_string(),
                                           "--requests",
                                           "50",
                                           "--warmup",
                                           "0",
                                           "--concurrency",
                                           "2",
                                           "--vertices",
                                           "100",
                                           "--timeout",
                                           "10",
                                           "--json",
                                           "--max-p99",
                                           "10000"};
    SECTION("a limit a healthy run surely meets") {
        const run_result r = run_fflight(args);
        const json report = bench_json(r);
        check_healthy_bench(report);
        check_verdict_as_said(r, report);
        REQUIRE(report.at("thresholds").size() == 1);
        const json& th = report.at("thresholds")[0];
        CHECK(th.at("name") == "p99");
        CHECK(th.at("unit") == "ms");
        CHECK(th.at("limit") == 10000.0);
        CHECK(th.at("passed") == true);
        CHECK(th.at("measured").get<double>() == report.at("latency_ms").at("p99").get<double>());
    }
    SECTION("a limit no run can meet") {
        auto failing = args;
        failing.insert(failing.end(), {"--max-latency", "50:0.000001"});
        const run_result r = run_fflight(failing);
        INFO(r);
        CHECK(r.status == 3);
        CHECK(contains(r.err, "threshold --max-latency 50:1e-06 failed: latency p50 "));
        CHECK(contains(r.err, "over the limit 1e-06 ms"));
        json report;
        REQUIRE_NOTHROW(report = json::parse(r.out));
        check_verdict_as_said(r, report);
        CHECK(report.at("errors").empty());
        REQUIRE(report.at("thresholds").size() == 2);
        CHECK(report.at("thresholds")[0].at("name") == "p99");
        CHECK(report.at("thresholds")[0].at("passed") == true);
        CHECK(report.at("thresholds")[1].at("name") == "p50");
        CHECK(report.at("thresholds")[1].at("passed") == false);
        CHECK(report.at("thresholds")[1].at("measured").get<double>() ==
              report.at("latency_ms").at("p50").get<double>());
    }
    SECTION("the text report says them too") {
        auto text = args;
        text.erase(std::find(text.begin(), text.end(), "--json"));
        text.insert(text.end(), {"--max-latency", "50:0.000001", "--max-latency", "99.9:10000,90:10000"});
        const run_result r = run_fflight(text);
        INFO(r);
        CHECK(r.status == 3);
        CHECK(contains(r.out, "threshold --max-p99 10000: p99 "));
        CHECK(contains(r.out, "limit 10000 ms: passed"));
        CHECK(contains(r.out, "threshold --max-latency 50:1e-06: p50 "));
        CHECK(contains(r.out, "limit 1e-06 ms: FAILED"));
        // --max-latency repeated and comma-separated: every one judged.
        CHECK(contains(r.out, "threshold --max-latency 99.9:10000: p99.9 "));
        CHECK(contains(r.out, "threshold --max-latency 90:10000: p90 "));
    }
}

TEST_CASE("fflight bench --arrival poisson: the jobs of its seeded schedule, the seed in the report",
          "[client][bench_arrivals]") {
    server_process s = server_process::start();
    const double rate = 200, seconds = 1.5;
    const std::uint64_t seed = 7;
    const std::vector<std::string> args = {"bench",      "--server", s.address().to_string(),
                                           "--rate",     "200",      "--duration",
                                           "1.5",        "--warmup", "0",
                                           "--vertices", "100",      "--arrival",
                                           "poisson",    "--seed",   std::to_string(seed)};
    // The jobs measured are those due within the duration (no warm-up: from the start).
    arrival_schedule schedule(arrival_schedule::kind::poisson, rate, seed);
    std::uint64_t due = 0;
    while (schedule.next() < seconds) ++due;
    REQUIRE(due != static_cast<std::uint64_t>(rate * seconds));  // not the constant schedule's count
    auto with_json = args;
    with_json.push_back("--json");
    const run_result r = run_fflight(with_json);
    const json report = open_loop_json(r);
    check_healthy_bench(report);
    CHECK(report.at("arrival") == "poisson");
    CHECK(report.at("seed") == seed);
    CHECK(report.at("jobs") == due);
    CHECK(report.at("send_lateness").at("sent") == due);

    const run_result text = run_fflight(args);
    INFO(text);
    CHECK(contains(text.out, "(poisson arrivals, seed 7)"));
}

TEST_CASE("fflight bench --interval: a time series whose intervals add up to the run", "[client][bench_interval]") {
    server_process s = server_process::start();
    const double seconds = 2, interval = 0.5;
    const std::vector<std::string> args = {"bench",
                                           "--server",
                                           s.address().to_string(),
                                           "--duration",
                                           "2",
                                           "--warmup",
                                           "0.2",
                                           "--concurrency",
                                           "2",
                                           "--vertices",
                                           "100",
                                           "--timeout",
                                           "10",
                                           "--interval",
                                           "0.5",
                                           "--json"};
    const run_result r = run_fflight(args);
    const json report = bench_json(r);
    check_healthy_bench(report);
    const json& series = report.at("intervals");
    INFO(report.dump(2));
    // Four full intervals, and perhaps one more for the answers after the last.
    const double expected = seconds / interval;
    CHECK(static_cast<double>(series.size()) >= expected - 1);
    CHECK(static_cast<double>(series.size()) <= expected + 1);
    std::uint64_t jobs = 0, errors = 0;
    double at = 0;
    for (const auto& i : series) {
        jobs += i.at("jobs").get<std::uint64_t>();
        errors += i.at("errors").get<std::uint64_t>();
        CHECK(i.at("start_s").get<double>() == Approx(at).margin(1e-6));
        at = i.at("start_s").get<double>() + i.at("seconds").get<double>();
        if (i.at("jobs").get<std::uint64_t>() > 0) {
            CHECK(i.at("p50_ms").get<double>() <= i.at("p99_ms").get<double>());
            CHECK(i.at("p99_ms").get<double>() <= i.at("max_ms").get<double>());
            CHECK(i.at("max_ms").get<double>() <= report.at("latency_ms").at("max").get<double>());
        }
    }
    CHECK(jobs == report.at("jobs").get<std::uint64_t>());
    CHECK(errors == 0);
    // One line on stderr for each.
    std::size_t lines = 0;
    for (std::size_t p = r.err.find(" jobs ok, "); p != std::string::npos; p = r.err.find(" jobs ok, ", p + 1)) ++lines;
    CHECK(lines == series.size());
}

TEST_CASE("fflight bench gives up on a server that stops answering after --timeout", "[client]") {
    // Closed loop: each connection waits for its job's answer; at the end it waits --timeout
    // more, then counts the job as timed out.
    server_process s = server_process::start();
    const auto start = std::chrono::steady_clock::now();
    auto running = std::async(std::launch::async, [&] {
        return run_fflight({"bench", "--server", s.address().to_string(), "--duration", "1", "--warmup", "0",
                            "--concurrency", "4", "--vertices", "200", "--timeout", "1", "--json"},
                           30s);
    });
    std::this_thread::sleep_for(500ms);
    s.signal(SIGSTOP);
    const run_result r = running.get();
    const auto took = std::chrono::steady_clock::now() - start;
    s.signal(SIGCONT);
    INFO(r);
    CHECK_FALSE(r.timed_out);
    CHECK(r.status == 1);
    CHECK(took < 8s);
    json report;
    REQUIRE_NOTHROW(report = json::parse(r.out));
    CHECK(report.at("errors").value("timeout", 0) == 4);  // the one job in flight on each
    CHECK(report.at("jobs").get<std::uint64_t>() > 0);    // before the stop
}

TEST_CASE("fflight bench spreads its connections over two servers", "[client]") {
    server_process a = server_process::start(), b = server_process::start();
    const double a_before = server_jobs(a), b_before = server_jobs(b);
    const json report = bench_json(
        run_fflight({"bench", "--server", a.address().to_string() + "," + b.address().to_string(), "--duration", "1.5",
                     "--warmup", "0.3", "--concurrency", "4", "--vertices", "500", "--timeout", "10", "--json"}));
    check_healthy_bench(report);
    REQUIRE(report.at("servers").size() == 2);
    CHECK(report.at("servers")[0] == a.address().to_string());
    CHECK(report.at("servers")[1] == b.address().to_string());
    const double a_jobs = server_jobs(a) - a_before, b_jobs = server_jobs(b) - b_before;
    INFO("server A ran " << a_jobs << " jobs, server B " << b_jobs);
    CHECK(a_jobs > 0);
    CHECK(b_jobs > 0);
    // Two connections each, one job in flight per connection: about the same load.
    CHECK(std::min(a_jobs, b_jobs) > 0.5 * std::max(a_jobs, b_jobs));
    CHECK(a_jobs + b_jobs >= report.at("jobs").get<double>());
}

TEST_CASE("fflight bench reconnects past a server killed and restarted on the same port", "[client]") {
    // As through a load balancer whose replica dies: each connection's job in flight fails, the
    // connection is reopened to the same address (after backoff, while nothing listens), and the
    // run completes its jobs on the new server.
    const std::string address = "127.0.0.1:" + std::to_string(free_port());
    std::optional<server_process> first(server_process::start({"--listen", address}));
    constexpr std::uint64_t requests = 4000;
    constexpr int concurrency = 4;
    auto running = std::async(std::launch::async, [&] {
        return run_fflight(
            {"bench", "--server", address, "--requests", std::to_string(requests), "--warmup", "0", "--concurrency",
             std::to_string(concurrency), "--vertices", "200", "--timeout", "30", "--json"},
            120s);
    });
    // Kill it once it has done some of the work, not all of it.
    const auto give_up = std::chrono::steady_clock::now() + 30s;
    while (server_jobs(*first) < 200.0 && std::chrono::steady_clock::now() < give_up) std::this_thread::sleep_for(10ms);
    const double done_before_kill = server_jobs(*first);
    first->signal(SIGKILL);
    first->wait(10s);
    first.reset();
    std::this_thread::sleep_for(300ms);  // connections find nothing listening for a while
    server_process second = server_process::start({"--listen", address});
    const run_result r = running.get();
    INFO(r);
    INFO("the first server had done " << done_before_kill << " jobs when killed");
    REQUIRE(done_before_kill < static_cast<double>(requests));
    CHECK_FALSE(r.timed_out);
    CHECK(r.status <= 1);  // 1 when a job was in flight at the kill
    json report;
    REQUIRE_NOTHROW(report = json::parse(r.out));
    INFO(report.dump(2));
    const auto jobs = report.at("jobs").get<std::uint64_t>();
    const auto reconnects = report.at("reconnects").get<std::uint64_t>();
    std::uint64_t errors = 0;
    for (const auto& [code, n] : report.at("errors").items()) {
        CHECK(code == "connection_error");
        errors += n.get<std::uint64_t>();
    }
    // At most one in flight each when the server dies, and once more for a
    // connection that, reopened at once, was taken into the dying server's
    // listen queue before its exit closed it (seen under load: 6 errors and
    // 6 reconnects over 4 connections).
    CHECK(errors <= static_cast<std::uint64_t>(2 * concurrency));
    CHECK(jobs + errors == requests);
    CHECK(reconnects >= 1);
    CHECK(reconnects <= static_cast<std::uint64_t>(2 * concurrency));
    CHECK(server_jobs(second) > 0.0);  // the rest ran on the restarted server
    CHECK(contains(r.err, "reconnecting"));
}

TEST_CASE("fflight bench loses no job past a server drained (SIGTERM) and restarted on the same port",
          "[client][bench_drain]") {
    // As through a load balancer during a rolling update: the server's notice says it computes
    // nothing more on each connection; bench sends no more there, reopens it once its answers are
    // in, and sends again what was refused (unavailable) or left unanswered. No job fails.
    const std::string address = "127.0.0.1:" + std::to_string(free_port());
    std::optional<server_process> first(server_process::start({"--listen", address}));
    constexpr std::uint64_t requests = 4000;
    constexpr int concurrency = 8;
    auto running = std::async(std::launch::async, [&] {
        return run_fflight(
            {"bench", "--server", address, "--requests", std::to_string(requests), "--warmup", "0", "--concurrency",
             std::to_string(concurrency), "--vertices", "200", "--timeout", "60", "--json"},
            180s);
    });
    const auto give_up = std::chrono::steady_clock::now() + 30s;
    while (server_jobs(*first) < 200.0 && std::chrono::steady_clock::now() < give_up) std::this_thread::sleep_for(10ms);
    const double done_before = server_jobs(*first);
    first->signal(SIGTERM);
    CHECK(first->wait(30s) == 0);
    first.reset();
    server_process second = server_process::start({"--listen", address});
    const run_result r = running.get();
    INFO(r);
    INFO("the first server had done " << done_before << " jobs at the signal");
    REQUIRE(done_before < static_cast<double>(requests));
    CHECK_FALSE(r.timed_out);
    CHECK(r.status == 0);
    json report;
    REQUIRE_NOTHROW(report = json::parse(r.out));
    INFO(report.dump(2));
    CHECK(report.at("errors").empty());
    CHECK(report.at("jobs").get<std::uint64_t>() == requests);
    CHECK(report.at("drained").get<std::uint64_t>() >= 1);
    CHECK(report.at("drained").get<std::uint64_t>() <= static_cast<std::uint64_t>(concurrency));
    CHECK(report.at("resent").get<std::uint64_t>() <= static_cast<std::uint64_t>(concurrency));
    CHECK(report.at("reconnects").get<std::uint64_t>() == 0);  // drained, not failed
    CHECK(server_jobs(second) > 0.0);                          // the rest ran on the new server
}

TEST_CASE("fflight bench ended by SIGINT reports what it measured until then", "[client][bench_interrupt]") {
    server_process s = server_process::start();
    // A shell starts it, signals it 2 s in, and waits: its report is the shell's output.
    const run_result r =
        run_program("/bin/sh",
                    {"-c",
                     "\"$0\" bench --server \"$1\" --duration 120 --warmup 0.2 --concurrency 4 --vertices 500 --json & "
                     "p=$!; sleep 2; kill -INT $p; wait $p",
                     fflight_path(), s.address().to_string()},
                    60s);
    INFO(r);
    CHECK_FALSE(r.timed_out);
    CHECK(r.status == 0);
    CHECK(contains(r.err, "interrupted"));
    json report;
    REQUIRE_NOTHROW(report = json::parse(r.out));
    CHECK(report.at("interrupted") == true);
    CHECK(report.at("errors").empty());
    CHECK(report.at("jobs").get<std::uint64_t>() > 0);
    CHECK(report.at("seconds").get<double>() > 0.5);
    CHECK(report.at("seconds").get<double>() < 30.0);  // not the 120 asked for
    CHECK(report.at("jobs").get<double>() ==
          Approx(server_jobs(s) - report.at("warmup").at("jobs").get<double>()).margin(8));
}

TEST_CASE("fflight bench --token-file: load on a server that requires a token", "[client]") {
    temp_dir dir("fflight_client");
    const std::string secret = "bench-token-0123456789abcdef";
    const std::string token_file = dir.file("token");
    write_file(token_file, secret + "\n");
    server_process s = server_process::start({"--token-file", token_file});
    const std::vector<std::string> args = {"bench",      "--server",      s.address().to_string(),
                                           "--requests", "100",           "--warmup",
                                           "0",          "--concurrency", "2",
                                           "--vertices", "200",           "--timeout",
                                           "10",         "--json"};

    SECTION("with the token: no errors") {
        auto with = args;
        with.insert(with.end(), {"--token-file", token_file});
        const json report = bench_json(run_fflight(with));
        check_healthy_bench(report);
        CHECK(report.at("jobs") == 100);
    }
    SECTION("without it: every job refused as unauthorized, and the connections kept") {
        const run_result r = run_fflight(args);
        INFO(r);
        CHECK(r.status == 1);
        json report;
        REQUIRE_NOTHROW(report = json::parse(r.out));
        INFO(report.dump(2));
        CHECK(report.at("jobs") == 0);
        CHECK(report.at("errors").size() == 1);
        CHECK(report.at("errors").value("unauthorized", 0) == 100);
        CHECK(report.at("reconnects") == 0);
    }
    SECTION("an unreadable token file is a usage error naming it") {
        auto with = args;
        with.insert(with.end(), {"--token-file", dir.file("missing")});
        const run_result r = run_fflight(with);
        INFO(r);
        CHECK(r.status == 2);
        CHECK(contains(r.err, "missing"));
    }
}
