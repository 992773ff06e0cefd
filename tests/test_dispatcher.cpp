// The dispatcher (fflight/dispatcher.hpp) on a fake backend that records
// its launches and can be held: batching, its limits, a full queue, the
// vertex budget, completions, errors and stop, without OpenCL or a server.
#include <catch2/catch.hpp>

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <set>
#include <stdexcept>
#include <vector>

#include "fflight/dispatcher.hpp"
#include "held_backend.hpp"

using namespace fflight;

namespace {

using test::held_backend;

using test::make_job;
using test::outcomes;

struct setup {
    held_backend* backend;
    std::unique_ptr<dispatcher> d;
    explicit setup(dispatch_limits limits, std::size_t devices = 1) {
        auto b = std::make_unique<held_backend>(devices);
        backend = b.get();
        d = std::make_unique<dispatcher>(std::move(b), limits);
    }
};

dispatch_limits no_delay() {
    dispatch_limits l;
    l.max_queue_delay = std::chrono::microseconds(0);
    return l;
}

}  // namespace

TEST_CASE("every accepted job completes once, with its job handed back and its colors", "[dispatcher]") {
    outcomes got;  // before the dispatcher: it outlives the worker threads that fill it
    setup s(no_delay());
    const std::vector<std::size_t> sizes = {1, 0, 17, 1000, 3};
    for (const std::size_t n : sizes) {
        CHECK(s.d->submit(make_job(n), got.completion()) == dispatcher::admission::accepted);
    }
    s.d->wait_idle();
    REQUIRE(got.list.size() == sizes.size());
    std::multiset<std::size_t> seen;
    for (const job_outcome& o : got.list) {
        REQUIRE(o.job);
        CHECK(!o.error);
        CHECK(o.colors.vertex_count == o.job->mesh.vertex_count);
        CHECK(o.colors.front.as<float>()[0] == static_cast<float>(o.job->mesh.vertex_count));
        CHECK(o.stats.device == "fake:0");
        CHECK(o.stats.batch_size >= 1);
        seen.insert(o.job->mesh.vertex_count);
    }
    CHECK(seen == std::multiset<std::size_t>(sizes.begin(), sizes.end()));
    CHECK(s.d->queued_jobs() == 0);
    CHECK(s.d->pending_vertices() == 0);
}

TEST_CASE("small jobs waiting behind a launch share the next ones, up to --max-batch", "[dispatcher]") {
    dispatch_limits l = no_delay();
    l.max_batch_jobs = 4;
    outcomes got;  // before the dispatcher: it outlives the worker threads that fill it
    setup s(l);
    s.backend->hold();
    REQUIRE(s.d->submit(make_job(5), got.completion()) == dispatcher::admission::accepted);
    s.backend->wait_running(1);
    for (int i = 0; i < 10; ++i)
        REQUIRE(s.d->submit(make_job(10), got.completion()) == dispatcher::admission::accepted);
    CHECK(s.d->queued_jobs() == 10);
    CHECK(s.d->pending_vertices() == 105);
    s.backend->release();
    s.d->wait_idle();
    using sizes = std::vector<std::size_t>;
    CHECK(s.backend->batches() == std::vector<sizes>{{5}, {10, 10, 10, 10}, {10, 10, 10, 10}, {10, 10}});
    std::size_t fours = 0;
    for (const job_outcome& o : got.list) fours += o.stats.batch_size == 4;
    CHECK(fours == 8);
}

TEST_CASE("a batch stops at --max-batch-vertices; large jobs and other formats run apart", "[dispatcher]") {
    dispatch_limits l = no_delay();
    l.max_batch_vertices = 100;
    l.large_job_vertices = 200;
    outcomes got;  // before the dispatcher: it outlives the worker threads that fill it
    setup s(l);
    s.backend->hold();
    REQUIRE(s.d->submit(make_job(1), got.completion()) == dispatcher::admission::accepted);
    s.backend->wait_running(1);
    for (const std::size_t n : {40, 40, 300, 40, 40, 40}) {
        REQUIRE(s.d->submit(make_job(n), got.completion()) == dispatcher::admission::accepted);
    }
    REQUIRE(s.d->submit(make_job(7, color_format::unorm8), got.completion()) == dispatcher::admission::accepted);
    s.backend->release();
    s.d->wait_idle();
    using sizes = std::vector<std::size_t>;
    // Small jobs of one format are gathered from behind the large one.
    CHECK(s.backend->batches() == std::vector<sizes>{{1}, {40, 40}, {300}, {40, 40}, {40}, {7}});
    CHECK(got.list.size() == 8);
}

TEST_CASE("a small job waits up to --max-queue-delay-us for company", "[dispatcher]") {
    dispatch_limits l;
    l.max_queue_delay = std::chrono::seconds(5);
    l.max_batch_jobs = 2;  // two make a full batch, which goes at once
    outcomes got;          // before the dispatcher: it outlives the worker threads that fill it
    setup s(l);
    const auto start = std::chrono::steady_clock::now();
    REQUIRE(s.d->submit(make_job(3), got.completion()) == dispatcher::admission::accepted);
    REQUIRE(s.d->submit(make_job(4), got.completion()) == dispatcher::admission::accepted);
    s.d->wait_idle();
    CHECK(std::chrono::steady_clock::now() - start < std::chrono::seconds(5));
    CHECK(s.backend->batches() == std::vector<std::vector<std::size_t>>{{3, 4}});
}

TEST_CASE("past --max-queue a job is busy, and its completion never runs", "[dispatcher]") {
    dispatch_limits l = no_delay();
    l.max_queued_jobs = 2;
    outcomes got;  // before the dispatcher: it outlives the worker threads that fill it
    setup s(l);
    std::atomic<int> refused_ran{0};
    s.backend->hold();
    REQUIRE(s.d->submit(make_job(1), got.completion()) == dispatcher::admission::accepted);
    s.backend->wait_running(1);  // running, no longer queued
    CHECK(s.d->submit(make_job(1), got.completion()) == dispatcher::admission::accepted);
    CHECK(s.d->submit(make_job(1), got.completion()) == dispatcher::admission::accepted);
    CHECK(s.d->submit(make_job(1), [&](job_outcome&&) { ++refused_ran; }) == dispatcher::admission::busy);
    CHECK(s.d->queued_jobs() == 2);
    s.backend->release();
    s.d->wait_idle();
    CHECK(got.list.size() == 3);
    CHECK(refused_ran == 0);
    CHECK(s.d->submit(make_job(1), got.completion()) == dispatcher::admission::accepted);
}

TEST_CASE("past --max-pending-vertices a job is busy, unless nothing else is pending", "[dispatcher]") {
    dispatch_limits l = no_delay();
    l.max_pending_vertices = 100;
    outcomes got;  // before the dispatcher: it outlives the worker threads that fill it
    setup s(l);
    s.backend->hold();
    REQUIRE(s.d->submit(make_job(60), got.completion()) == dispatcher::admission::accepted);
    s.backend->wait_running(1);
    CHECK(s.d->submit(make_job(50), got.completion()) == dispatcher::admission::busy);
    CHECK(s.d->submit(make_job(40), got.completion()) == dispatcher::admission::accepted);
    CHECK(s.d->pending_vertices() == 100);
    CHECK(s.d->submit(make_job(1), got.completion()) == dispatcher::admission::busy);
    s.backend->release();
    s.d->wait_idle();
    CHECK(s.d->pending_vertices() == 0);
    // A job bigger than the whole budget still runs, alone.
    CHECK(s.d->submit(make_job(500), got.completion()) == dispatcher::admission::accepted);
    s.d->wait_idle();
    CHECK(got.list.size() == 3);
}

TEST_CASE("each device runs its own launch at the same time", "[dispatcher]") {
    dispatch_limits l = no_delay();
    l.max_batch_jobs = 1;  // one launch each (a large job's slices may run on either device)
    outcomes got;          // before the dispatcher: it outlives the worker threads that fill it
    setup s(l, 2);
    s.backend->hold();
    for (int i = 0; i < 2; ++i) {
        REQUIRE(s.d->submit(make_job(700), got.completion()) == dispatcher::admission::accepted);
    }
    s.backend->wait_running(2);  // would wait forever with one worker
    s.backend->release();
    s.d->wait_idle();
    REQUIRE(got.list.size() == 2);
    CHECK(got.list[0].stats.device != got.list[1].stats.device);
}

TEST_CASE("a failed launch hands each of its jobs the error", "[dispatcher]") {
    dispatch_limits l = no_delay();
    outcomes got;  // before the dispatcher: it outlives the worker threads that fill it
    setup s(l);
    s.backend->fail();
    s.backend->hold();
    REQUIRE(s.d->submit(make_job(1), got.completion()) == dispatcher::admission::accepted);
    s.backend->wait_running(1);
    for (int i = 0; i < 3; ++i) REQUIRE(s.d->submit(make_job(2), got.completion()) == dispatcher::admission::accepted);
    s.backend->release();
    s.d->wait_idle();
    REQUIRE(got.list.size() == 4);
    for (const job_outcome& o : got.list) {
        REQUIRE(o.error);
        CHECK(o.job);
        CHECK_THROWS_WITH(std::rethrow_exception(o.error), "the fake device failed");
    }
}

TEST_CASE("stop: accepted jobs still finish, later ones are refused as stopped", "[dispatcher]") {
    outcomes got;  // before the dispatcher: it outlives the worker threads that fill it
    setup s(no_delay());
    s.backend->hold();
    REQUIRE(s.d->submit(make_job(1), got.completion()) == dispatcher::admission::accepted);
    s.backend->wait_running(1);
    REQUIRE(s.d->submit(make_job(2), got.completion()) == dispatcher::admission::accepted);
    s.d->stop();
    CHECK(s.d->submit(make_job(3), got.completion()) == dispatcher::admission::stopped);
    s.backend->release();
    s.d.reset();  // joins the workers
    CHECK(got.list.size() == 2);
}
