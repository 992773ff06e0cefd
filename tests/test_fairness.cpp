// Fairness between owners (connections) in the dispatcher: an owner
// streaming large jobs and one sending many small jobs, both backlogged, get
// about equal shares of vertices (within one slice at every point), whatever
// the sizes; priorities still come first. The held backend makes the launch
// order deterministic: the tests look at launches, never at durations.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <vector>

#include "fflight/dispatcher.hpp"
#include "held_backend.hpp"

using namespace fflight;
using namespace std::chrono_literals;

namespace {

using test::held_backend;
using test::make_job;
using test::outcomes;

constexpr std::size_t big_job = 400;  // the large jobs' size: no small job has it

struct shares {
    std::size_t big = 0, small = 0;
    std::size_t worst_gap = 0;  // the largest |big - small| after any launch while both had work
};

// Each launch's vertices, to the big owner (items of big_job jobs) or the
// small one (the rest, but the first launch: the blocker); the gap is
// measured while neither had all of `total` yet.
shares measure(const std::vector<std::vector<held_backend::item>>& launches, std::size_t total) {
    shares s;
    for (std::size_t l = 1; l < launches.size(); ++l) {
        for (const auto& i : launches[l]) (i.job_vertices == big_job ? s.big : s.small) += i.count;
        if (s.big < total && s.small < total) {
            const std::size_t gap = s.big > s.small ? s.big - s.small : s.small - s.big;
            s.worst_gap = std::max(s.worst_gap, gap);
        }
    }
    return s;
}

}  // namespace

TEST_CASE("an owner streaming large jobs and one sending small jobs share the vertices equally",
          "[dispatcher][fairness]") {
    const std::size_t slice = 40, total = 2 * big_job;
    // Small jobs of one vertex in batches of 4 (the large owner would take
    // 10 times the small one's share if they alternated by launch), and of
    // 10 vertices in batches of up to 64 (the small owner would take 16 times).
    using sizes = std::pair<std::size_t, std::size_t>;
    const sizes p = GENERATE(sizes{1, 4}, sizes{10, 64});
    const std::size_t small_job = p.first, batch_jobs = p.second;
    INFO("small jobs of " << small_job << " vertices, batches of up to " << batch_jobs << " jobs");
    dispatch_limits l;
    l.max_queue_delay = 0us;
    l.large_job_vertices = 100;
    l.slice_vertices = slice;
    l.max_batch_jobs = batch_jobs;
    outcomes got;  // before the dispatcher: it outlives the worker threads that fill it
    auto b = std::make_unique<held_backend>();
    held_backend* backend = b.get();
    dispatcher d(std::move(b), l);
    backend->hold();
    submit_options blocker, big, small;
    blocker.owner = 3;
    big.owner = 1;
    small.owner = 2;
    REQUIRE(d.submit(make_job(1), got.completion(), blocker) == dispatcher::admission::accepted);
    backend->wait_launches(1);  // everything below queues behind it
    for (std::size_t v = 0; v < total; v += big_job)
        REQUIRE(d.submit(make_job(big_job), got.completion(), big) == dispatcher::admission::accepted);
    for (std::size_t v = 0; v < total; v += small_job)
        REQUIRE(d.submit(make_job(small_job), got.completion(), small) == dispatcher::admission::accepted);
    backend->release();
    d.wait_idle();
    const shares s = measure(backend->launches(), total);
    CHECK(s.big == total);
    CHECK(s.small == total);
    CHECK(s.worst_gap <= slice);
    CHECK(got.list.size() == 1 + total / big_job + total / small_job);
}

TEST_CASE("a small job of a new owner waits at most one slice of a streaming owner", "[dispatcher][fairness]") {
    dispatch_limits l;
    l.max_queue_delay = 0us;
    l.large_job_vertices = 100;
    l.slice_vertices = 50;
    outcomes got;  // before the dispatcher
    auto b = std::make_unique<held_backend>();
    held_backend* backend = b.get();
    dispatcher d(std::move(b), l);
    backend->hold();
    submit_options big, small;
    big.owner = 1;
    small.owner = 2;
    for (int i = 0; i < 3; ++i)
        REQUIRE(d.submit(make_job(big_job), got.completion(), big) == dispatcher::admission::accepted);
    backend->wait_launches(1);  // its first slice runs: it has been served one slice
    REQUIRE(d.submit(make_job(7), got.completion(), small) == dispatcher::admission::accepted);
    backend->release();
    d.wait_idle();
    const auto jobs = backend->launched_jobs();
    REQUIRE(jobs.size() >= 2);
    CHECK(jobs[1] == 7);  // right after the slice that was running when it came
}

TEST_CASE("priorities come before the owners' shares", "[dispatcher][fairness][priority]") {
    dispatch_limits l;
    l.max_queue_delay = 0us;
    l.large_job_vertices = 100;
    l.slice_vertices = 50;
    l.max_batch_jobs = 1;
    l.priority_step = 1h;  // no aging within the test
    outcomes got;          // before the dispatcher
    auto b = std::make_unique<held_backend>();
    held_backend* backend = b.get();
    dispatcher d(std::move(b), l);
    backend->hold();
    submit_options big, small_low, small_high;
    big.owner = 1;
    small_low.owner = 2;
    small_low.priority = job_priority::low;
    small_high.owner = 2;
    small_high.priority = job_priority::high;
    REQUIRE(d.submit(make_job(big_job), got.completion(), big) == dispatcher::admission::accepted);
    backend->wait_launches(1);
    // Owner 2's low jobs wait behind owner 1's normal job although owner 2
    // was served less; its high one goes first.
    REQUIRE(d.submit(make_job(2), got.completion(), small_low) == dispatcher::admission::accepted);
    REQUIRE(d.submit(make_job(3), got.completion(), small_low) == dispatcher::admission::accepted);
    REQUIRE(d.submit(make_job(4), got.completion(), small_high) == dispatcher::admission::accepted);
    backend->release();
    d.wait_idle();
    const std::vector<std::size_t> slices(big_job / 50 - 1, big_job);
    std::vector<std::size_t> expected{big_job, 4};
    expected.insert(expected.end(), slices.begin(), slices.end());
    expected.insert(expected.end(), {2, 3});
    CHECK(backend->launched_jobs() == expected);
}
