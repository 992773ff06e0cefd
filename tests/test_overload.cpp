// Overload by time: the throughput estimate (an EWMA of vertex-lights per
// second, weighted by each launch's duration), and the dispatcher's decision
// to refuse a job busy when the queued work's estimated time would pass
// max_queue_time, with a retry_after that says when it would fit. The held
// backend keeps every launch running until released, so no launch is
// measured while the decisions are made: the estimate is the start value.
#include <catch2/catch.hpp>

#include <cmath>

#include "fflight/dispatcher.hpp"
#include "fflight/throughput_estimate.hpp"
#include "held_backend.hpp"

using namespace fflight;
using namespace std::chrono_literals;

using test::held_backend;
using test::make_job;
using test::outcomes;

TEST_CASE("the throughput estimate moves toward the launches' rate by their duration", "[dispatcher][overload]") {
    const double start = 1000, tau = 2;
    throughput_estimate e(start, std::chrono::duration<double>(tau));
    CHECK(e.per_second() == start);
    CHECK(e.seconds_for(500, 1) == Approx(0.5));
    CHECK(e.seconds_for(500, 2) == Approx(0.25));
    // One launch of tau seconds at 3000/s: 1 - 1/e of the way.
    e.observe(3000 * tau, tau);
    const double after_one = start + (1 - std::exp(-1.0)) * (3000 - start);
    CHECK(e.per_second() == Approx(after_one));
    // Many short launches at one rate: the same as one long one of their total time.
    throughput_estimate a(start, std::chrono::duration<double>(tau)), b(start, std::chrono::duration<double>(tau));
    for (int i = 0; i < 1000; ++i) a.observe(5000 * 0.001, 0.001);
    b.observe(5000 * 1.0, 1.0);
    CHECK(a.per_second() == Approx(b.per_second()).epsilon(1e-9));
    // It converges to a steady rate, and ignores launches without a time or work.
    for (int i = 0; i < 100; ++i) a.observe(5000 * 1.0, 1.0);
    CHECK(a.per_second() == Approx(5000));
    a.observe(100, 0);
    a.observe(0, 1);
    a.observe(std::nan(""), 1);
    CHECK(a.per_second() == Approx(5000));
    CHECK(throughput_estimate(0).per_second() > 0);  // never divides by zero
}

TEST_CASE("a job that would push the queued work past max_queue_time is refused busy, with when it would fit",
          "[dispatcher][overload]") {
    dispatch_limits l;
    l.max_queue_delay = 0us;
    l.max_batch_jobs = 1;
    l.initial_rate = 1000;  // vertex-lights per second: a job of n vertices (no lights) is n ms
    l.max_queue_time = 1000ms;
    outcomes got;  // before the dispatcher
    auto b = std::make_unique<held_backend>();
    held_backend* backend = b.get();
    dispatcher d(std::move(b), l);
    backend->hold();
    // A job bigger than the bound into an empty queue is taken: it runs (held).
    REQUIRE(d.submit(make_job(5000), got.completion()) == dispatcher::admission::accepted);
    backend->wait_launches(1);
    CHECK(d.queue_seconds() == 0);  // running work is not queued work
    REQUIRE(d.submit(make_job(500), got.completion()) == dispatcher::admission::accepted);
    REQUIRE(d.submit(make_job(400), got.completion()) == dispatcher::admission::accepted);
    CHECK(d.queue_seconds() == Approx(0.9));
    busy_hint hint;
    CHECK(d.submit(make_job(300), got.completion(), {}, &hint) == dispatcher::admission::busy);
    CHECK(hint.why == busy_hint::reason::queue_time);
    CHECK(hint.retry_after == 200ms);  // 900 + 300 vertex-lights at 1000/s is 200 ms over the bound
    CHECK(hint.queue_seconds == Approx(0.9));
    // Lights count: 2 lights make a job of 100 vertices 200 vertex-lights.
    auto lit = make_job(100);
    lit->scene.lights.resize(2);
    CHECK(d.submit(std::move(lit), got.completion(), {}, &hint) == dispatcher::admission::busy);
    CHECK(hint.retry_after == 100ms);
    // What fits exactly is taken.
    REQUIRE(d.submit(make_job(100), got.completion()) == dispatcher::admission::accepted);
    CHECK(d.queue_seconds() == Approx(1.0));
    backend->release();
    d.wait_idle();
    CHECK(got.list.size() == 4);
    for (const job_outcome& o : got.list) CHECK(!o.error);
}

TEST_CASE("max_queue_time 0 turns the time bound off; the count bound's busy says when to retry",
          "[dispatcher][overload]") {
    dispatch_limits l;
    l.max_queue_delay = 0us;
    l.max_batch_jobs = 1;
    l.initial_rate = 1000;
    l.max_queue_time = 0ms;
    l.max_queued_jobs = 3;
    outcomes got;  // before the dispatcher
    auto b = std::make_unique<held_backend>();
    held_backend* backend = b.get();
    dispatcher d(std::move(b), l);
    backend->hold();
    REQUIRE(d.submit(make_job(1), got.completion()) == dispatcher::admission::accepted);
    backend->wait_launches(1);
    // 3 queued jobs of 2000 vertices: 6 s of work, no time bound.
    for (int i = 0; i < 3; ++i) REQUIRE(d.submit(make_job(2000), got.completion()) == dispatcher::admission::accepted);
    busy_hint hint;
    CHECK(d.submit(make_job(10), got.completion(), {}, &hint) == dispatcher::admission::busy);
    CHECK(hint.why == busy_hint::reason::queued_jobs);
    CHECK(hint.retry_after == 2000ms);  // one queued job (2000 vertex-lights at 1000/s) must start first
    CHECK(hint.queue_seconds == Approx(6.0));
    backend->release();
    d.wait_idle();
    CHECK(got.list.size() == 4);
}

TEST_CASE("the estimate follows the measured launches", "[dispatcher][overload]") {
    dispatch_limits l;
    l.initial_rate = 1;  // absurdly slow: any measured launch is faster
    outcomes got;        // before the dispatcher
    dispatcher d(std::make_unique<held_backend>(), l);
    REQUIRE(d.submit(make_job(1000), got.completion()) == dispatcher::admission::accepted);
    d.wait_idle();
    CHECK(d.rate() > 1);
}
