#include "fflight/dispatcher.hpp"

#include <algorithm>

namespace fflight {

using clock_type = std::chrono::steady_clock;

dispatcher::dispatcher(std::unique_ptr<compute_backend> backend, dispatch_limits limits)
    : backend_(std::move(backend)), limits_(limits) {
    for (std::size_t d = 0; d < backend_->device_count(); ++d) {
        workers_.emplace_back([this, d] { work(d); });
    }
}

dispatcher::~dispatcher() {
    stop();
    for (auto& t : workers_) t.join();
}

dispatcher::admission dispatcher::submit(std::unique_ptr<job> j, job_completion done) {
    const std::size_t vertices = j->mesh.vertex_count;
    const unsigned key = backend_->batch_key(*j);
    {
        std::lock_guard lock(mutex_);
        if (stopping_) return admission::stopped;
        // A job bigger than the vertex budget is admitted only into an empty
        // pipeline, so it can run at all.
        const bool over_budget = pending_vertices_ + vertices > limits_.max_pending_vertices && pending_vertices_ != 0;
        if (queue_.size() >= limits_.max_queued_jobs || over_budget) return admission::busy;
        pending_vertices_ += vertices;
        queue_.push_back({std::move(j), std::move(done), clock_type::now(), key});
    }
    work_ready_.notify_one();
    return admission::accepted;
}

void dispatcher::stop() {
    {
        std::lock_guard lock(mutex_);
        stopping_ = true;
    }
    work_ready_.notify_all();
}

void dispatcher::wait_idle() {
    std::unique_lock lock(mutex_);
    idle_.wait(lock, [&] { return queue_.empty() && running_ == 0; });
}

std::size_t dispatcher::queued_jobs() const {
    std::lock_guard lock(mutex_);
    return queue_.size();
}

std::size_t dispatcher::pending_vertices() const {
    std::lock_guard lock(mutex_);
    return pending_vertices_;
}

// Takes the oldest job and, when it is small, the compatible small jobs
// behind it, waiting up to max_queue_delay (from the oldest job's arrival)
// for the batch to fill. Called with the lock held and the queue non-empty.
std::vector<dispatcher::entry> dispatcher::next_batch(std::unique_lock<std::mutex>& lock) {
    std::vector<entry> batch;
    batch.push_back(std::move(queue_.front()));
    queue_.pop_front();
    const entry& first = batch.front();
    if (first.j->mesh.vertex_count >= limits_.large_job_vertices) return batch;

    std::size_t vertices = first.j->mesh.vertex_count;
    const auto deadline = first.enqueued + limits_.max_queue_delay;
    const unsigned key = first.key;
    for (;;) {
        for (auto it = queue_.begin(); it != queue_.end() && batch.size() < limits_.max_batch_jobs;) {
            const std::size_t n = it->j->mesh.vertex_count;
            if (it->key == key && n < limits_.large_job_vertices && vertices + n <= limits_.max_batch_vertices) {
                vertices += n;
                batch.push_back(std::move(*it));
                it = queue_.erase(it);
            } else {
                ++it;
            }
        }
        const bool full = batch.size() >= limits_.max_batch_jobs || vertices >= limits_.max_batch_vertices;
        if (full || stopping_ || clock_type::now() >= deadline) return batch;
        work_ready_.wait_until(lock, deadline);
    }
}

void dispatcher::work(std::size_t device) {
    const std::string& path = backend_->device(device).path;
    for (;;) {
        std::vector<entry> batch;
        {
            std::unique_lock lock(mutex_);
            work_ready_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
            if (queue_.empty()) return;  // stopping, and nothing left
            batch = next_batch(lock);
            ++running_;
        }
        // Another worker may take what this one left behind.
        work_ready_.notify_one();

        const auto start = clock_type::now();
        std::vector<job_outcome> outcomes(batch.size());
        std::vector<job*> jobs(batch.size());
        std::vector<lit_colors*> outputs(batch.size());
        std::exception_ptr error;
        try {
            for (std::size_t i = 0; i < batch.size(); ++i) {
                outcomes[i].colors = lit_colors::allocate(batch[i].j->scene, batch[i].j->mesh.vertex_count);
                jobs[i] = batch[i].j.get();
                outputs[i] = &outcomes[i].colors;
            }
            backend_->run(device, jobs, outputs);
        } catch (...) {
            error = std::current_exception();
        }
        const auto end = clock_type::now();
        const auto us = [](auto d) {
            return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(d).count());
        };

        std::size_t vertices = 0;
        for (std::size_t i = 0; i < batch.size(); ++i) {
            vertices += batch[i].j->mesh.vertex_count;
            job_outcome& o = outcomes[i];
            o.stats = {us(start - batch[i].enqueued), us(end - start), batch.size(), path};
            o.error = error;
            o.job = std::move(batch[i].j);
            batch[i].done(std::move(o));
        }
        {
            std::lock_guard lock(mutex_);
            pending_vertices_ -= vertices;
            --running_;
        }
        idle_.notify_all();
    }
}

}  // namespace fflight
