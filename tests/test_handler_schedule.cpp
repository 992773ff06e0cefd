// Scheduling through the request handler: deadline_ms and --default-deadline
// answered deadline_exceeded without compute, the deadline counted from when
// the transport read the job, priorities carried to the dispatcher, and a
// connection's jobs cancelled by owner. The backend is held so that every
// order is deterministic.
#include <catch2/catch.hpp>

#include <chrono>
#include <condition_variable>
#include <future>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "fflight/dispatcher.hpp"
#include "fflight/request_handler.hpp"
#include "held_backend.hpp"

using namespace fflight;
using namespace std::chrono_literals;

namespace {

using test::held_backend;

// A light job of `n` vertices with extra fields.
std::string job_text(int id, std::size_t n, const std::string& fields = "") {
    std::string p, q;
    for (std::size_t i = 0; i < n; ++i) {
        p += std::string(i ? "," : "") + "0,0,0";
        q += std::string(i ? "," : "") + "0,0,1";
    }
    return "{\"id\":" + std::to_string(id) + (fields.empty() ? "" : "," + fields) + ",\"mesh\":{\"positions\":[" + p +
           "],\"normals\":[" + q + "]}}";
}

struct fixture {
    held_backend* backend;
    // Declared before the dispatcher: completions write into them.
    std::vector<std::promise<response>> answers = std::vector<std::promise<response>>(8);
    std::unique_ptr<dispatcher> jobs;
    std::unique_ptr<request_handler> handler;
    explicit fixture(dispatch_limits l = {}) {
        auto b = std::make_unique<held_backend>();
        backend = b.get();
        l.max_queue_delay = 0us;
        l.max_batch_jobs = 1;
        l.priority_step = 1h;
        jobs = std::make_unique<dispatcher>(std::move(b), l);
        handler = std::make_unique<request_handler>(*jobs, decode_limits{}, server_info{});
        handler->set_state(service_state::ready);
    }
    ~fixture() {
        backend->release();
        jobs.reset();
    }
    std::future<response> send(std::size_t slot, const std::string& text, delivery how = {}) {
        handler->handle_json(text, how, [this, slot](response&& r) { answers[slot].set_value(std::move(r)); });
        return answers[slot].get_future();
    }
};

response get(std::future<response>& f) {
    REQUIRE(f.wait_for(30s) == std::future_status::ready);
    return f.get();
}

}  // namespace

TEST_CASE("a job whose deadline_ms passes behind queued work is answered deadline_exceeded, not computed",
          "[handler][deadline]") {
    fixture f;
    f.backend->hold();
    auto first = f.send(0, job_text(1, 1));
    f.backend->wait_items(1);
    auto late = f.send(1, job_text(2, 2, R"("deadline_ms":1)"));
    auto fine = f.send(2, job_text(3, 3, R"("deadline_ms":3600000)"));
    std::this_thread::sleep_for(10ms);
    f.backend->release();
    const response r = get(late);
    CHECK_FALSE(r.ok);
    CHECK(r.code == error_code::deadline_exceeded);
    CHECK(r.id == "2");
    CHECK_THAT(r.message, Catch::Contains("waited") && Catch::Contains("deadline of 1.0 ms"));
    CHECK(get(first).ok);
    CHECK(get(fine).ok);
    CHECK(f.backend->launched_jobs() == std::vector<std::size_t>{1, 3});
    CHECK(f.jobs->counters().expired == 1);
}

TEST_CASE("a queued job's deadline_exceeded answer comes at its deadline, before the job ahead of it is done",
          "[handler][deadline]") {
    fixture f;
    f.backend->hold();
    auto first = f.send(0, job_text(1, 1));
    f.backend->wait_items(1);  // job 1 holds the only device until released
    auto late = f.send(1, job_text(2, 2, R"("deadline_ms":1)"));
    const response r = get(late);  // with the device still held
    CHECK(r.code == error_code::deadline_exceeded);
    CHECK(first.wait_for(0s) == std::future_status::timeout);  // job 1 not answered yet
    CHECK(f.jobs->counters().expired == 1);
    f.backend->release();
    CHECK(get(first).ok);
    CHECK(f.backend->launched_jobs() == std::vector<std::size_t>{1});  // 2 never computed
}

TEST_CASE("--default-deadline applies to jobs without deadline_ms", "[handler][deadline]") {
    fixture f;
    f.handler->set_default_deadline(1ms);
    f.backend->hold();
    // Its own long deadline: with the default's 1 ms it could expire before a
    // busy machine's worker takes it, and nothing would ever reach the device.
    auto first = f.send(0, job_text(1, 1, R"("deadline_ms":3600000)"));
    f.backend->wait_items(1);
    auto late = f.send(1, job_text(2, 2));
    auto own = f.send(2, job_text(3, 3, R"("deadline_ms":3600000)"));  // its own deadline wins
    std::this_thread::sleep_for(10ms);
    f.backend->release();
    CHECK(get(late).code == error_code::deadline_exceeded);
    CHECK(get(own).ok);
    CHECK(f.backend->launched_jobs() == std::vector<std::size_t>{1, 3});
}

TEST_CASE("a job's deadline runs from when the transport read it", "[handler][deadline]") {
    fixture f;
    delivery how;
    how.read_at = std::chrono::steady_clock::now() - 10s;  // read long ago, waited for a decoder
    auto late = f.send(0, job_text(1, 1, R"("deadline_ms":5000)"), how);
    const response r = get(late);
    CHECK(r.code == error_code::deadline_exceeded);
    CHECK(f.backend->launched_jobs().empty());
}

TEST_CASE("priority from the request orders the dispatcher's queue", "[handler][priority]") {
    fixture f;
    f.backend->hold();
    auto first = f.send(0, job_text(1, 1));
    f.backend->wait_items(1);
    auto low = f.send(1, job_text(2, 2, R"("priority":"low")"));
    auto normal = f.send(2, job_text(3, 3));
    auto high = f.send(3, job_text(4, 4, R"("priority":"high")"));
    f.backend->release();
    for (auto* a : {&first, &low, &normal, &high}) CHECK(get(*a).ok);
    CHECK(f.backend->launched_jobs() == std::vector<std::size_t>{1, 4, 3, 2});
}

TEST_CASE("cancelling an owner answers its queued jobs at once, and they are never computed", "[handler][cancel]") {
    fixture f;
    f.backend->hold();
    delivery a, b;
    a.owner = 11;
    b.owner = 12;
    auto first = f.send(0, job_text(1, 1), b);
    f.backend->wait_items(1);
    auto gone = f.send(1, job_text(2, 2), a);
    auto kept = f.send(2, job_text(3, 3), b);
    CHECK(f.jobs->cancel(11) == 1);
    CHECK(get(gone).code == error_code::unavailable);
    f.backend->release();
    CHECK(get(first).ok);
    CHECK(get(kept).ok);
    CHECK(f.backend->launched_jobs() == std::vector<std::size_t>{1, 3});
    CHECK(f.jobs->counters().cancelled == 1);
}
