// The asynchronous face of the compute backends: a bounded job queue, dynamic
// batching of small jobs into one launch (a maximum batch size and a maximum
// queue delay, as Triton's dynamic batcher), large jobs cut into slices that
// take turns with the small jobs' batches (as chunked prefill), priorities
// with aging, fair shares of vertices between owners (connections), deadlines,
// cancellation by owner, one worker thread per device, and one thread that
// answers queued jobs deadline_exceeded at their deadline (not when a device
// next looks at the queue).
// Completions run on a worker thread (or on cancel()'s caller, or the
// deadline thread): keep them short (post to an executor).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "fflight/compute_backend.hpp"
#include "fflight/throughput_estimate.hpp"

namespace fflight {

struct dispatch_limits {
    std::size_t max_queued_jobs = 1024;              // queued (not yet running) jobs
    std::size_t max_pending_vertices = 1u << 26;     // queued + running vertices (memory bound)
    std::size_t max_batch_jobs = 64;                 // jobs in one launch
    std::size_t max_batch_vertices = 1u << 18;       // vertices in one launch of small jobs
    std::size_t large_job_vertices = 1u << 16;       // from here on a job runs alone, in slices
    std::size_t slice_vertices = 1u << 15;           // a large job's slice (rounded up to the vector width)
    std::chrono::microseconds max_queue_delay{100};  // how long a small batch waits to fill
    // A high job is queued as if it had arrived this much earlier, a low one
    // this much later: high goes first, and a low job waiting longer than
    // twice this goes before newer high ones (it never starves).
    std::chrono::milliseconds priority_step{100};
    // Overload by time: a job that would make the queued work's estimated
    // time (its vertex-lights over the devices' measured rate) exceed this is
    // refused busy at once (0: off). A job into an empty queue is always taken.
    std::chrono::milliseconds max_queue_time{1000};
    double initial_rate = 50e6;  // vertex-lights per second per device, until launches are measured
};

// Why a job was refused busy, and when to retry.
struct busy_hint {
    enum class reason { queued_jobs, pending_vertices, queue_time };
    reason why = reason::queued_jobs;
    // When enough of the queue should have drained to take it (at least 1 ms).
    std::chrono::milliseconds retry_after{1};
    double queue_seconds = 0;  // the queued work's estimated time when it was refused
};

enum class job_priority { high, normal, low };

// How a job is scheduled (JOB-FORMAT.md "Scheduling a job").
struct submit_options {
    job_priority priority = job_priority::normal;
    // Its compute must start within this of `received`, else it is answered
    // deadline_exceeded without being computed; a large job whose deadline
    // passes between slices stops there.
    std::optional<std::chrono::microseconds> deadline;
    // When the job was read (the deadline's origin); the submit if unset.
    std::optional<std::chrono::steady_clock::time_point> received;
    std::uint64_t owner = 0;  // who submitted it (a connection): cancel(owner) drops its jobs
};

struct dispatch_counters {
    std::uint64_t expired = 0;    // answered deadline_exceeded (never computed, or stopped between slices)
    std::uint64_t cancelled = 0;  // dropped from the queue or stopped between slices by cancel()
    std::uint64_t slices = 0;     // slices of large jobs run
};

struct job_stats {
    std::uint64_t queue_us = 0;                    // from submit to the start of its (first) launch
    std::uint64_t compute_us = 0;                  // the launch it ran in, or the sum of its slices
    std::size_t batch_size = 0;                    // jobs in that launch (1 for a large job's slices)
    std::string device;                            // the backend path ("opencl:…", "reference")
    std::size_t slices = 0;                        // launches it took: 1, or a large job's slices
    job_priority priority = job_priority::normal;  // as it was submitted (the metrics count queue time by it)
};

struct job_outcome {
    std::unique_ptr<fflight::job> job;  // handed back (its buffers return to the pool when dropped)
    lit_colors colors;
    job_stats stats;
    std::exception_ptr error;  // set when the launch failed, or the job expired (fflight::error
                               // deadline_exceeded) or was cancelled (fflight::error unavailable)
};

using job_completion = std::function<void(job_outcome&&)>;

class dispatcher {
  public:
    enum class admission { accepted, busy, stopped };

    dispatcher(std::unique_ptr<compute_backend> backend, dispatch_limits limits = {});
    ~dispatcher();  // stop() and join
    dispatcher(const dispatcher&) = delete;
    dispatcher& operator=(const dispatcher&) = delete;

    // Queues `j`; `done` runs once, on a worker thread, unless the job is not
    // accepted (then it never runs and `j` is dropped).
    // A busy job's `hint` (if given) says why and when to retry.
    admission submit(std::unique_ptr<job> j, job_completion done, submit_options options = {},
                     busy_hint* hint = nullptr);

    // Drops the queued jobs of `owner` and stops its running large jobs at
    // their next slice; their completions run with an `unavailable` error
    // (here for the queued ones). Returns how many jobs it reached.
    std::size_t cancel(std::uint64_t owner);

    // Finishes every accepted job, then stops the workers; later submits get `stopped`.
    void stop();
    // Blocks until nothing is queued or running.
    void wait_idle();

    std::size_t queued_jobs() const;
    std::size_t pending_vertices() const;
    dispatch_counters counters() const;
    // The queued (not yet launched) work's estimated time, and the rate it is
    // estimated with (vertex-lights per second per device).
    double queue_seconds() const;
    double rate() const;
    compute_backend& backend() { return *backend_; }
    const dispatch_limits& limits() const { return limits_; }

  private:
    using clock_type = std::chrono::steady_clock;
    struct entry {
        std::unique_ptr<job> j;
        job_completion done;
        clock_type::time_point enqueued, received;
        clock_type::time_point order;  // enqueued, moved by the priority step
        std::optional<clock_type::time_point> deadline;
        std::optional<std::chrono::microseconds> deadline_after;
        std::uint64_t owner = 0;
        std::uint64_t weight = 1;  // vertex-lights per vertex: its lights (at least 1)
        unsigned key = 0;
        bool large = false;
        // A large job's progress: written by the worker running its slice
        // (running), the flags under the lock.
        bool running = false, started = false, cancelled = false;
        std::size_t next_vertex = 0;
        lit_colors colors;
        job_stats stats;
        std::exception_ptr error;
    };
    using entry_list = std::list<entry>;
    struct work;

    void work_loop(std::size_t device);
    bool take_work(std::unique_lock<std::mutex>& lock, work& w);
    void take_batch(std::unique_lock<std::mutex>& lock, entry_list::iterator first, entry_list& level, work& w,
                    std::size_t max_vertices);
    void expire(clock_type::time_point now, entry_list& finished);
    void finish(entry_list& level, entry_list::iterator e, entry_list& finished);
    void run_batch(std::size_t device, work& w);
    void run_slice(std::size_t device, work& w);
    void deliver(entry_list& finished);
    std::size_t entries() const;
    // The deadline thread: sleeps until the earliest deadline of the entries
    // not on a device, and expires them then (dispatcher_schedule.cpp).
    void watch_loop();
    void watch(clock_type::time_point deadline);  // an entry with this deadline is waiting (the lock held)
    clock_type::time_point earliest_deadline() const;

    std::unique_ptr<compute_backend> backend_;
    dispatch_limits limits_;
    std::size_t slice_ = 1;  // slice_vertices, a multiple of every device's vector width
    mutable std::mutex mutex_;
    std::condition_variable work_ready_;
    std::condition_variable idle_;
    std::condition_variable deadline_ready_;  // the deadline thread's: an earlier deadline, or stop()
    // What the deadline thread sleeps until: min while it is awake (it looks
    // at the queue itself before sleeping again), max when nothing waits with a deadline.
    clock_type::time_point watch_until_ = clock_type::time_point::min();
    entry_list levels_[3];       // by job_priority, each in arrival order
    std::size_t queued_ = 0;     // jobs not started
    std::size_t available_ = 0;  // entries not on a device
    std::size_t deadlines_ = 0;  // entries with a deadline
    std::size_t pending_vertices_ = 0;
    std::uint64_t pending_work_ = 0;  // vertex-lights of pending_vertices_
    std::uint64_t queued_work_ = 0;   // vertex-lights not yet launched
    throughput_estimate rate_;
    std::size_t running_ = 0;
    std::size_t completing_ = 0;  // finished, completions not yet run
    // Fairness between owners (connections): what each owner with entries
    // was served, in vertices (dispatcher_schedule.cpp).
    struct owner_share {
        std::uint64_t served = 0;     // vertices taken for it; a newcomer starts level with the least served
        std::size_t entries = 0;      // its entries in the levels
        std::uint64_t last_turn = 0;  // when it last went (turns_), 0 for never
        bool last_was_slice = false;
    };
    std::uint64_t turns_ = 0;
    std::unordered_map<std::uint64_t, owner_share> owners_;
    void join(std::uint64_t owner);
    void leave(std::uint64_t owner);
    bool stopping_ = false;
    dispatch_counters counters_;
    std::vector<std::thread> workers_;
    std::thread watcher_;
};

}  // namespace fflight
