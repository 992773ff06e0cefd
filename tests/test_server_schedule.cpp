// fflightd's scheduling end to end, on 127.0.0.1: a job whose deadline_ms
// passes behind queued work is answered deadline_exceeded and counted, a
// connection closed with queued work has it dropped and counted, and info
// reports the scheduling options. Counters and answers, never durations.
#include <sys/socket.h>

#include <cstdlib>
#include <map>
#include <string>
#include <thread>

#include "connection.hpp"
#include "fflight/benchmark_scene.hpp"
#include "server_process.hpp"
#include "test_support.hpp"

using namespace fflight;
using namespace fflight::test;
using namespace std::chrono_literals;
using client::connection;

namespace {

const std::chrono::milliseconds io_timeout = [] {
    const char* v = std::getenv("FFLIGHT_TEST_IO_TIMEOUT");
    const long seconds = v && *v ? std::strtol(v, nullptr, 10) : 0;
    return std::chrono::milliseconds(seconds > 0 ? seconds * 1000 : 60000);
}();

double counter(connection& c, const std::string& name) {
    c.send(encode_simple_request("\"s\"", op_kind::stats), io_timeout);
    const response r = c.receive(io_timeout);
    REQUIRE(std::holds_alternative<stats_snapshot>(r.body));
    for (const auto& [n, v] : std::get<stats_snapshot>(r.body).values) {
        if (n == name) return v;
    }
    FAIL("no counter " << name);
    return -1;
}

// A JSON light job of one vertex with `fields` ("\"deadline_ms\":1").
std::string tiny_job(const std::string& id, const std::string& fields) {
    return "{\"id\":" + id + "," + fields + ",\"lights\":[{}],\"mesh\":{\"positions\":[0,0,0],\"normals\":[0,0,1]}}\n";
}

}  // namespace

TEST_CASE("a job whose deadline_ms passes behind a heavy job is answered deadline_exceeded", "[server][schedule]") {
    // One slice per heavy job: the tiny one waits all of it. Decoded in
    // order on the I/O thread (not offloaded), the heavy job is queued first.
    server_process s = server_process::start({"--slice-vertices", "1000000", "--offload-vertices", "1000000"});
    connection c = s.connect();
    const job heavy = benchmark_job(200000, 64);
    // In one write: a client descheduled between two sends could see the
    // heavy job done before the tiny one arrives.
    const binary_message m = encode_binary_request("1", heavy);
    std::string bytes = m.head;
    for (const auto section : m.sections) bytes.append(reinterpret_cast<const char*>(section.data()), section.size());
    bytes += tiny_job("2", "\"deadline_ms\":1");
    bytes += tiny_job("3", "\"deadline_ms\":3600000,\"priority\":\"low\"");  // a high one would take 2 along
    c.send(bytes, io_timeout);
    int expired = 0, ok = 0;
    for (int k = 0; k < 3; ++k) {
        const response r = c.receive(io_timeout);
        INFO("response " << r.id << ": " << to_string(r.code) << " " << r.message);
        if (r.id == "2") {
            CHECK(r.code == error_code::deadline_exceeded);
            CHECK_THAT(r.message, Catch::Contains("waited"));
            expired += r.code == error_code::deadline_exceeded;
        } else {
            CHECK(r.ok);
            ok += r.ok;
        }
    }
    CHECK(expired == 1);
    CHECK(ok == 2);
    CHECK(counter(c, "jobs_expired") == 1);
}

TEST_CASE("a connection closed with queued work has it dropped, and counted", "[server][schedule]") {
    // The reference device: a job takes long enough that some of the connection's are still queued
    // or running when it is reset. (On OpenCL a job took 12 ms: a TSan run once saw the server
    // finish all six between the watcher's poll and the reset, and nothing was left to cancel.)
    server_process s = server_process::start({"--max-batch", "1", "--device", "reference"});
    const job heavy = benchmark_job(200000, 64);
    const binary_message request = encode_binary_request("0", heavy);
    {
        connection c = s.connect();
        for (int k = 0; k < 6; ++k) c.send(request, io_timeout);
        // Wait until the server has them (one running, the rest queued), then reset.
        connection watcher = s.connect();
        for (int tries = 0; tries < 6000 && counter(watcher, "queue_depth") < 1; ++tries) {
            std::this_thread::sleep_for(10ms);
        }
        const linger reset{1, 0};
        REQUIRE(::setsockopt(c.native_handle(), SOL_SOCKET, SO_LINGER, &reset, sizeof reset) == 0);
        c.close();
    }
    connection c = s.connect();
    double cancelled = 0;
    for (int tries = 0; tries < 6000 && (cancelled = counter(c, "jobs_cancelled")) < 1; ++tries) {
        std::this_thread::sleep_for(10ms);
    }
    CHECK(cancelled >= 1);
    // Nothing of that connection is left to compute.
    double pending = -1;
    for (int tries = 0; tries < 6000 && (pending = counter(c, "pending_vertices")) != 0; ++tries) {
        std::this_thread::sleep_for(10ms);
    }
    CHECK(pending == 0);
    CHECK(counter(c, "jobs") + cancelled <= 6);  // jobs answered ok, and those dropped, at most what was sent
}

TEST_CASE("info reports the scheduling options", "[server][schedule]") {
    server_process s =
        server_process::start({"--slice-vertices", "4096", "--default-deadline", "250", "--max-queue-time", "750"});
    connection c = s.connect();
    c.send(encode_simple_request("1", op_kind::info), io_timeout);
    const response r = c.receive(io_timeout);
    REQUIRE(std::holds_alternative<server_info>(r.body));
    std::map<std::string, std::uint64_t> limits;
    for (const auto& [name, value] : std::get<server_info>(r.body).limits) limits[name] = value;
    CHECK(limits["slice_vertices"] == 4096);
    CHECK(limits["default_deadline_ms"] == 250);
    CHECK(limits["max_deadline_ms"] == max_deadline_ms);
    CHECK(limits.count("priority_step_ms") == 1);
    CHECK(limits["max_queue_time_ms"] == 750);
}
