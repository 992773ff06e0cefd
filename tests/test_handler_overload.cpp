// Overload through the request handler: a busy answer carries the
// dispatcher's retry_after_ms and says why (the queue's estimated time, or
// its count). The backend is held, so no launch is measured and the estimate
// stays at its start value: every number here is computed from it.
#include <catch2/catch.hpp>

#include <chrono>
#include <future>
#include <string>
#include <vector>

#include "fflight/dispatcher.hpp"
#include "fflight/request_handler.hpp"
#include "held_backend.hpp"

using namespace fflight;
using namespace std::chrono_literals;

namespace {

using test::held_backend;

// A light job of `n` vertices and no lights.
std::string job_text(int id, std::size_t n) {
    std::string p, q;
    for (std::size_t i = 0; i < n; ++i) {
        p += std::string(i ? "," : "") + "0,0,0";
        q += std::string(i ? "," : "") + "0,0,1";
    }
    return "{\"id\":" + std::to_string(id) + ",\"lights\":[],\"mesh\":{\"positions\":[" + p + "],\"normals\":[" + q +
           "]}}";
}

response get(std::future<response>& f) {
    REQUIRE(f.wait_for(30s) == std::future_status::ready);
    return f.get();
}

}  // namespace

TEST_CASE("a busy answer carries retry_after_ms and why", "[handler][overload]") {
    const bool by_time = GENERATE(true, false);
    dispatch_limits l;
    l.max_queue_delay = 0us;
    l.max_batch_jobs = 1;
    l.initial_rate = 1000;  // vertex-lights per second
    l.max_queue_time = by_time ? 100ms : 0ms;
    l.max_queued_jobs = by_time ? 1024 : 2;
    std::vector<std::promise<response>> answers(8);  // before the dispatcher: completions write into them
    auto b = std::make_unique<held_backend>();
    held_backend* backend = b.get();
    dispatcher jobs(std::move(b), l);
    request_handler handler(jobs, decode_limits{}, server_info{});
    handler.set_state(service_state::ready);
    auto send = [&](std::size_t slot, const std::string& text) {
        handler.handle_json(text, {}, [&answers, slot](response&& r) { answers[slot].set_value(std::move(r)); });
        return answers[slot].get_future();
    };
    backend->hold();
    auto first = send(0, job_text(1, 1));
    backend->wait_items(1);
    auto a = send(1, job_text(2, 60));  // 60 ms of queued work
    auto c = send(2, job_text(3, 30));  // 90 ms
    auto refused = send(3, job_text(4, 50));
    const response r = get(refused);
    CHECK_FALSE(r.ok);
    CHECK(r.code == error_code::busy);
    CHECK(r.id == "4");
    if (by_time) {
        CHECK(r.retry_after_ms == 40);  // 90 + 50 ms of work is 40 ms over the bound of 100
        CHECK_THAT(r.message, Catch::Contains("about 90 ms") && Catch::Contains("--max-queue-time 100 ms") &&
                                  Catch::Contains("retry in about 40 ms"));
    } else {
        CHECK(r.retry_after_ms == 45);  // one of the 2 queued jobs (mean 45 vertex-lights) must start
        CHECK_THAT(r.message, Catch::Contains("queue is full") && Catch::Contains("retry in about 45 ms"));
    }
    backend->release();
    CHECK(get(first).ok);
    CHECK(get(a).ok);
    CHECK(get(c).ok);
}
