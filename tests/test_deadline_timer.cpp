// Deadlines that fire while the job is still queued (fflight/dispatcher.hpp):
// a queued job past its deadline is answered deadline_exceeded then, by the
// dispatcher's deadline thread, not when a device next looks at the queue.
// The only device is held on another job, so the order of the completions
// (and what was launched) shows it, never a duration: the waits below are
// guards against a hang, not timings.
#include <catch2/catch.hpp>

#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <vector>

#include "fflight/dispatcher.hpp"
#include "fflight/error.hpp"
#include "held_backend.hpp"

using namespace fflight;
using namespace std::chrono_literals;

namespace {

using test::held_backend;
using test::make_job;

// The completions' jobs (their vertex counts) and error codes, in completion
// order, with a wait for the nth. Declared before the dispatcher.
struct answers {
    std::mutex mutex;
    std::condition_variable changed;
    std::vector<std::size_t> order;
    std::vector<error_code> codes;  // internal for ok
    job_completion completion() {
        return [this](job_outcome&& o) {
            error_code code = error_code::internal;
            if (o.error) {
                try {
                    std::rethrow_exception(o.error);
                } catch (const error& e) {
                    code = e.code();
                } catch (...) {
                }
            }
            std::lock_guard lock(mutex);
            order.push_back(o.job->mesh.vertex_count);
            codes.push_back(o.error ? code : error_code::internal);
            changed.notify_all();
        };
    }
    // Whether `n` completions ran within the guard (a hang's, not a timing).
    bool wait_for(std::size_t n) {
        std::unique_lock lock(mutex);
        return changed.wait_for(lock, 30s, [&] { return order.size() >= n; });
    }
};

struct setup {
    held_backend* backend;
    std::unique_ptr<dispatcher> d;
    setup() {
        dispatch_limits l;
        l.max_queue_delay = 0us;
        auto b = std::make_unique<held_backend>();
        backend = b.get();
        d = std::make_unique<dispatcher>(std::move(b), l);
    }
    ~setup() {
        backend->release();  // a failed test must not leave the workers held
        d.reset();
    }
};

}  // namespace

TEST_CASE("a queued job is answered deadline_exceeded at its deadline, while the only device is still busy",
          "[dispatcher][deadline]") {
    answers got;  // before the dispatcher
    setup s;
    s.backend->hold();
    REQUIRE(s.d->submit(make_job(1), got.completion()) == dispatcher::admission::accepted);
    s.backend->wait_launches(1);  // job 1 holds the only device
    submit_options tight;
    tight.deadline = 1ms;
    REQUIRE(s.d->submit(make_job(2), got.completion(), tight) == dispatcher::admission::accepted);
    REQUIRE(got.wait_for(1));  // answered with the device still held
    {
        std::lock_guard lock(got.mutex);
        CHECK(got.order == std::vector<std::size_t>{2});
        CHECK(got.codes == std::vector<error_code>{error_code::deadline_exceeded});
    }
    CHECK(s.d->counters().expired == 1);
    CHECK(s.d->queued_jobs() == 0);
    CHECK(s.d->pending_vertices() == 1);  // job 1's, still running
    s.backend->release();
    s.d->wait_idle();
    CHECK(got.order == std::vector<std::size_t>{2, 1});
    CHECK(s.backend->launched_jobs() == std::vector<std::size_t>{1});  // 2 never computed
    CHECK(s.d->counters().expired == 1);
}

TEST_CASE("a tighter deadline queued after a looser one fires first, the looser job still queued",
          "[dispatcher][deadline]") {
    answers got;  // before the dispatcher
    setup s;
    s.backend->hold();
    REQUIRE(s.d->submit(make_job(1), got.completion()) == dispatcher::admission::accepted);
    s.backend->wait_launches(1);
    submit_options tight, loose;
    tight.deadline = 1ms;
    loose.deadline = 1h;
    REQUIRE(s.d->submit(make_job(3), got.completion(), loose) == dispatcher::admission::accepted);
    REQUIRE(s.d->submit(make_job(2), got.completion(), tight) == dispatcher::admission::accepted);
    REQUIRE(got.wait_for(1));
    {
        std::lock_guard lock(got.mutex);
        CHECK(got.order == std::vector<std::size_t>{2});
        CHECK(got.codes == std::vector<error_code>{error_code::deadline_exceeded});
    }
    CHECK(s.d->queued_jobs() == 1);  // 3, within its deadline
    s.backend->release();
    s.d->wait_idle();
    CHECK(got.order == std::vector<std::size_t>{2, 1, 3});
    CHECK(got.codes == std::vector<error_code>{error_code::deadline_exceeded, error_code::internal,
                                               error_code::internal});  // 1 and 3 ok
    CHECK(s.backend->launched_jobs() == std::vector<std::size_t>{1, 3});
    CHECK(s.d->counters().expired == 1);
}
