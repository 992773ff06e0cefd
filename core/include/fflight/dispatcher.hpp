// The asynchronous face of the compute backends: a bounded job queue, dynamic
// batching of small jobs into one launch (a maximum batch size and a maximum
// queue delay, as Triton's dynamic batcher), large jobs alone, one worker
// thread per device. Completions run on the worker thread: keep them short
// (post to an executor).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "fflight/compute_backend.hpp"

namespace fflight {

struct dispatch_limits {
    std::size_t max_queued_jobs = 1024;              // queued (not yet running) jobs
    std::size_t max_pending_vertices = 1u << 26;     // queued + running vertices (memory bound)
    std::size_t max_batch_jobs = 64;                 // jobs in one launch
    std::size_t max_batch_vertices = 1u << 18;       // vertices in one launch of small jobs
    std::size_t large_job_vertices = 1u << 16;       // from here on a job runs alone
    std::chrono::microseconds max_queue_delay{100};  // how long a small batch waits to fill
};

struct job_stats {
    std::uint64_t queue_us = 0;    // from submit to the start of its launch
    std::uint64_t compute_us = 0;  // the launch it ran in
    std::size_t batch_size = 0;    // jobs in that launch
    std::string device;            // the backend path ("opencl:…", "reference")
};

struct job_outcome {
    std::unique_ptr<fflight::job> job;  // handed back (its buffers return to the pool when dropped)
    lit_colors colors;
    job_stats stats;
    std::exception_ptr error;  // set when the launch failed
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
    admission submit(std::unique_ptr<job> j, job_completion done);

    // Finishes every accepted job, then stops the workers; later submits get `stopped`.
    void stop();
    // Blocks until nothing is queued or running.
    void wait_idle();

    std::size_t queued_jobs() const;
    std::size_t pending_vertices() const;
    compute_backend& backend() { return *backend_; }
    const dispatch_limits& limits() const { return limits_; }

  private:
    struct entry {
        std::unique_ptr<job> j;
        job_completion done;
        std::chrono::steady_clock::time_point enqueued;
        unsigned key;
    };

    void work(std::size_t device);
    std::vector<entry> next_batch(std::unique_lock<std::mutex>& lock);

    std::unique_ptr<compute_backend> backend_;
    dispatch_limits limits_;
    mutable std::mutex mutex_;
    std::condition_variable work_ready_;
    std::condition_variable idle_;
    std::deque<entry> queue_;
    std::size_t pending_vertices_ = 0;
    std::size_t running_ = 0;
    bool stopping_ = false;
    std::vector<std::thread> workers_;
};

}  // namespace fflight
