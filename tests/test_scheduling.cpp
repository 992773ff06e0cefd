// The dispatcher's scheduling (fflight/dispatcher.hpp): large jobs in slices
// between the small jobs' batches, sliced results equal to unsliced ones bit
// for bit, priorities, deadlines, cancellation. A backend that records its
// launches and can be held makes every order deterministic: the tests look
// at completions and launches, never at durations.
#include <catch2/catch.hpp>

#include <condition_variable>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "fflight/dispatcher.hpp"
#include "fflight/error.hpp"
#include "fflight/random_scene.hpp"
#include "fflight/reference.hpp"
#include "fflight/reference_backend.hpp"
#include "held_backend.hpp"
#include "slice_support.hpp"

using namespace fflight;
using namespace std::chrono_literals;

namespace {

using test::held_backend;

using test::make_job;
using test::outcomes;

struct setup {
    held_backend* backend;
    std::unique_ptr<dispatcher> d;
    explicit setup(dispatch_limits limits) {
        auto b = std::make_unique<held_backend>();
        backend = b.get();
        d = std::make_unique<dispatcher>(std::move(b), limits);
    }
};

dispatch_limits limits(std::size_t large, std::size_t slice) {
    dispatch_limits l;
    l.max_queue_delay = 0us;
    l.large_job_vertices = large;
    l.slice_vertices = slice;
    return l;
}

// The outcome's error code; internal when it has none (or another exception).
error_code code_of(const job_outcome& o) {
    if (!o.error) return error_code::internal;
    try {
        std::rethrow_exception(o.error);
    } catch (const error& e) {
        return e.code();
    } catch (...) {
    }
    return error_code::internal;
}

std::string message_of(const job_outcome& o) {
    if (!o.error) return "(no error)";
    try {
        std::rethrow_exception(o.error);
    } catch (const std::exception& e) {
        return e.what();
    }
}

}  // namespace

TEST_CASE("a large job runs in slices that cover it once, in order", "[dispatcher][slices]") {
    outcomes got;  // before the dispatcher: it outlives the worker threads that fill it
    setup s(limits(100, 30));
    REQUIRE(s.d->submit(make_job(100), got.completion()) == dispatcher::admission::accepted);
    s.d->wait_idle();
    using item = held_backend::item;
    CHECK(s.backend->launches() ==
          std::vector<std::vector<item>>{{{100, 0, 30}}, {{100, 30, 30}}, {{100, 60, 30}}, {{100, 90, 10}}});
    REQUIRE(got.list.size() == 1);
    CHECK(!got.list[0].error);
    CHECK(got.list[0].stats.slices == 4);
    CHECK(got.list[0].stats.batch_size == 1);
    CHECK(got.list[0].colors.vertex_count == 100);
    CHECK(s.d->counters().slices == 4);
    CHECK(s.d->pending_vertices() == 0);
}

TEST_CASE("a small job submitted behind a large one completes before it, between its slices", "[dispatcher][slices]") {
    outcomes got;  // before the dispatcher: it outlives the worker threads that fill it
    setup s(limits(100, 50));
    s.backend->hold();
    REQUIRE(s.d->submit(make_job(1000), got.completion()) == dispatcher::admission::accepted);
    s.backend->wait_launches(1);  // its first slice is on the device
    REQUIRE(s.d->submit(make_job(7), got.completion()) == dispatcher::admission::accepted);
    REQUIRE(s.d->submit(make_job(8), got.completion()) == dispatcher::admission::accepted);
    s.backend->release();
    s.d->wait_idle();
    CHECK(got.order() == std::vector<std::size_t>{7, 8, 1000});
    // One slice, then the small jobs (one batch), then the other slices.
    const auto launches = s.backend->launches();
    REQUIRE(launches.size() == 1 + 1 + 19);
    CHECK(launches[1] == std::vector<held_backend::item>{{7, 0, 7}, {8, 0, 8}});
    CHECK(got.of(1000).stats.slices == 20);
}

TEST_CASE("slices are rounded up to the devices' vector width", "[dispatcher][slices]") {
    struct wide final : compute_backend {
        device_description d{"wide", "wide", 1, 8};
        std::vector<std::pair<std::size_t, std::size_t>> items;
        std::size_t device_count() const override { return 1; }
        const device_description& device(std::size_t) const override { return d; }
        unsigned batch_key(const job&) const override { return 0; }
        using compute_backend::run;
        void run(std::size_t, std::span<const work_item> w) override {
            for (const work_item& i : w) items.emplace_back(i.first, i.count);
        }
    };
    auto b = std::make_unique<wide>();
    wide* backend = b.get();
    outcomes got;  // before the dispatcher
    dispatcher d(std::move(b), limits(10, 5));
    REQUIRE(d.submit(make_job(20), got.completion()) == dispatcher::admission::accepted);
    d.wait_idle();
    using p = std::pair<std::size_t, std::size_t>;
    CHECK(backend->items == std::vector<p>{{0, 8}, {8, 8}, {16, 4}});
}

TEST_CASE("sliced results equal unsliced ones bit for bit on the CPU reference", "[dispatcher][slices]") {
    random_scene_options o;
    o.vertices = 1000;
    for (const std::size_t slice : {1, 7, 16, 333, 999, 1000, 4096}) {
        std::mt19937_64 rng_a(77), rng_b(77);
        const job whole = random_job(rng_a, o);
        const lit_colors expected = [&] {
            lit_colors c = lit_colors::allocate(whole.scene, whole.mesh.vertex_count);
            reference_light(whole, c);
            return c;
        }();
        outcomes got;  // before the dispatcher
        dispatcher d(std::make_unique<reference_backend>(2), limits(1, slice));
        REQUIRE(d.submit(std::make_unique<job>(random_job(rng_b, o)), got.completion()) ==
                dispatcher::admission::accepted);
        d.wait_idle();
        REQUIRE(got.list.size() == 1);
        INFO("slice " << slice);
        CHECK(!got.list[0].error);
        CHECK(got.list[0].stats.slices == (o.vertices + slice - 1) / slice);
        CHECK(test::first_difference(expected, got.list[0].colors) == -1);
    }
}

TEST_CASE("high priority goes first, then normal, then low", "[dispatcher][priority]") {
    dispatch_limits l = limits(1u << 20, 1u << 20);
    l.max_batch_jobs = 1;
    l.priority_step = 1h;  // no aging within the test
    outcomes got;          // before the dispatcher
    setup s(l);
    s.backend->hold();
    REQUIRE(s.d->submit(make_job(1), got.completion()) == dispatcher::admission::accepted);
    s.backend->wait_launches(1);
    const std::pair<std::size_t, job_priority> jobs[] = {{2, job_priority::low},    {3, job_priority::normal},
                                                         {4, job_priority::high},   {5, job_priority::low},
                                                         {6, job_priority::normal}, {7, job_priority::high}};
    for (const auto& [n, p] : jobs) {
        submit_options opt;
        opt.priority = p;
        REQUIRE(s.d->submit(make_job(n), got.completion(), opt) == dispatcher::admission::accepted);
    }
    s.backend->release();
    s.d->wait_idle();
    CHECK(s.backend->launched_jobs() == std::vector<std::size_t>{1, 4, 7, 3, 6, 2, 5});
}

TEST_CASE("a low job that waited twice the priority step goes before newer high ones", "[dispatcher][priority]") {
    dispatch_limits l = limits(1u << 20, 1u << 20);
    l.max_batch_jobs = 1;
    l.priority_step = 10ms;
    outcomes got;  // before the dispatcher
    setup s(l);
    s.backend->hold();
    REQUIRE(s.d->submit(make_job(1), got.completion()) == dispatcher::admission::accepted);
    s.backend->wait_launches(1);
    submit_options low, high;
    low.priority = job_priority::low;
    high.priority = job_priority::high;
    REQUIRE(s.d->submit(make_job(2), got.completion(), low) == dispatcher::admission::accepted);
    std::this_thread::sleep_for(30ms);  // > 2 steps: its order is now before any new high job's
    REQUIRE(s.d->submit(make_job(3), got.completion(), high) == dispatcher::admission::accepted);
    s.backend->release();
    s.d->wait_idle();
    CHECK(s.backend->launched_jobs() == std::vector<std::size_t>{1, 2, 3});
}

TEST_CASE("a job whose deadline passes in the queue is answered deadline_exceeded, never computed",
          "[dispatcher][deadline]") {
    outcomes got;  // before the dispatcher
    setup s(limits(1u << 20, 1u << 20));
    s.backend->hold();
    REQUIRE(s.d->submit(make_job(1), got.completion()) == dispatcher::admission::accepted);
    s.backend->wait_launches(1);
    submit_options tight, loose;
    tight.deadline = 1ms;
    loose.deadline = 1h;
    REQUIRE(s.d->submit(make_job(2), got.completion(), tight) == dispatcher::admission::accepted);
    REQUIRE(s.d->submit(make_job(3), got.completion(), loose) == dispatcher::admission::accepted);
    std::this_thread::sleep_for(5ms);  // past the tight deadline, the device still held
    s.backend->release();
    s.d->wait_idle();
    REQUIRE(got.list.size() == 3);
    const job_outcome& expired = got.of(2);
    REQUIRE(expired.error);
    CHECK(code_of(expired) == error_code::deadline_exceeded);
    CHECK_THAT(message_of(expired), Catch::Contains("waited") && Catch::Contains("not computed"));
    CHECK(expired.stats.queue_us >= 1000);
    CHECK(!got.of(3).error);
    CHECK(s.backend->launched_jobs() == std::vector<std::size_t>{1, 3});  // 2 never launched
    CHECK(s.d->counters().expired == 1);
    CHECK(s.d->pending_vertices() == 0);
    CHECK(s.d->queued_jobs() == 0);
}

TEST_CASE("a large job whose deadline passes between slices stops there", "[dispatcher][deadline]") {
    outcomes got;  // before the dispatcher
    setup s(limits(10, 10));
    s.backend->hold();
    submit_options opt;
    opt.deadline = 1s;  // time enough for its first slice to start, on a loaded machine and under ASan too
    REQUIRE(s.d->submit(make_job(100), got.completion(), opt) == dispatcher::admission::accepted);
    s.backend->wait_launches(1);          // its first slice started in time
    std::this_thread::sleep_for(1100ms);  // the deadline passes during it
    s.backend->release();
    s.d->wait_idle();
    REQUIRE(got.list.size() == 1);
    CHECK(code_of(got.list[0]) == error_code::deadline_exceeded);
    CHECK_THAT(message_of(got.list[0]), Catch::Contains("stopped after 10 of 100 vertices"));
    CHECK(s.backend->launches().size() == 1);
    CHECK(s.d->counters().expired == 1);
}

TEST_CASE("cancel drops an owner's queued jobs and stops its running large job at the next slice",
          "[dispatcher][cancel]") {
    outcomes got;  // before the dispatcher
    setup s(limits(10, 10));
    s.backend->hold();
    submit_options mine, theirs;
    mine.owner = 7;
    theirs.owner = 8;
    REQUIRE(s.d->submit(make_job(100), got.completion(), mine) == dispatcher::admission::accepted);
    s.backend->wait_launches(1);
    REQUIRE(s.d->submit(make_job(3), got.completion(), mine) == dispatcher::admission::accepted);
    REQUIRE(s.d->submit(make_job(4), got.completion(), theirs) == dispatcher::admission::accepted);
    CHECK(s.d->cancel(7) == 2);
    CHECK(got.order() == std::vector<std::size_t>{3});  // dropped at once
    CHECK(s.d->queued_jobs() == 1);
    s.backend->release();
    s.d->wait_idle();
    REQUIRE(got.list.size() == 3);
    CHECK(code_of(got.of(3)) == error_code::unavailable);
    CHECK(code_of(got.of(100)) == error_code::unavailable);
    CHECK(!got.of(4).error);
    CHECK(s.backend->launched_jobs() == std::vector<std::size_t>{100, 4});  // one slice, then the other owner's
    CHECK(s.d->counters().cancelled == 2);
    CHECK(s.d->cancel(7) == 0);
    CHECK(s.d->pending_vertices() == 0);
}
