// The dispatcher's public face and its workers; what a worker takes next is
// in dispatcher_schedule.cpp.
#include <pthread.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "dispatcher_internal.hpp"

namespace fflight {

dispatcher::dispatcher(std::unique_ptr<compute_backend> backend, dispatch_limits limits)
    : backend_(std::move(backend)), limits_(limits), rate_(limits.initial_rate) {
    std::size_t width = 1;
    for (std::size_t d = 0; d < backend_->device_count(); ++d) {
        width = std::max<std::size_t>(width, backend_->device(d).vector_width);
    }
    // Slices on vector boundaries: each is lit in place, and no two of them
    // share a chunk of the kernel.
    slice_ = (std::max<std::size_t>(limits_.slice_vertices, 1) + width - 1) / width * width;
    for (std::size_t d = 0; d < backend_->device_count(); ++d) {
        workers_.emplace_back([this, d] {
            ::pthread_setname_np(::pthread_self(), ("ffl-device" + std::to_string(d)).substr(0, 15).c_str());
            work_loop(d);
        });
    }
    watcher_ = std::thread([this] {
        ::pthread_setname_np(::pthread_self(), "ffl-deadlines");
        watch_loop();
    });
}

dispatcher::~dispatcher() {
    stop();
    for (auto& t : workers_) t.join();
    watcher_.join();
}

dispatcher::admission dispatcher::submit(std::unique_ptr<job> j, job_completion done, submit_options options,
                                         busy_hint* hint) {
    const std::size_t vertices = j->mesh.vertex_count;
    const auto now = clock_type::now();
    entry e;
    e.key = backend_->batch_key(*j);
    e.large = vertices >= limits_.large_job_vertices && vertices != 0;
    e.enqueued = now;
    e.received = options.received.value_or(now);
    e.order = now;
    if (options.priority == job_priority::high) e.order -= limits_.priority_step;
    if (options.priority == job_priority::low) e.order += limits_.priority_step;
    if (options.deadline) {
        e.deadline_after = options.deadline;
        e.deadline = e.received + *options.deadline;
    }
    e.owner = options.owner;
    e.stats.priority = options.priority;
    e.weight = std::max<std::uint64_t>(1, j->scene.lights.size());
    const std::uint64_t vertex_lights = vertices * e.weight;
    e.j = std::move(j);
    e.done = std::move(done);
    {
        std::lock_guard lock(mutex_);
        if (stopping_) return admission::stopped;
        // A job bigger than the vertex budget is admitted only into an empty
        // pipeline, so it can run at all.
        const bool over_budget = pending_vertices_ + vertices > limits_.max_pending_vertices && pending_vertices_ != 0;
        const double devices = static_cast<double>(workers_.size());
        const double bound = std::chrono::duration<double>(limits_.max_queue_time).count();
        const double after = rate_.seconds_for(static_cast<double>(queued_work_ + vertex_lights), workers_.size());
        const bool over_time = bound > 0 && queued_work_ != 0 && after > bound;
        if (queued_ >= limits_.max_queued_jobs || over_budget || over_time) {
            if (hint != nullptr) {
                // How much work must drain first, in vertex-lights.
                double excess = 0;
                if (queued_ >= limits_.max_queued_jobs) {
                    hint->why = busy_hint::reason::queued_jobs;
                    // (queued_ - max + 1) jobs must start, each about the queue's mean.
                    excess = static_cast<double>(queued_ - limits_.max_queued_jobs + 1) *
                             static_cast<double>(queued_work_) / static_cast<double>(std::max<std::size_t>(1, queued_));
                } else if (over_budget) {
                    hint->why = busy_hint::reason::pending_vertices;
                    const double vertices_over =
                        static_cast<double>(pending_vertices_ + vertices - limits_.max_pending_vertices);
                    excess = vertices_over * static_cast<double>(pending_work_) /
                             static_cast<double>(std::max<std::size_t>(1, pending_vertices_));
                } else {
                    hint->why = busy_hint::reason::queue_time;
                    excess = (after - bound) * rate_.per_second() * devices;
                }
                // (to the next whole ms, not counting rounding dust)
                const double ms = std::ceil(rate_.seconds_for(excess, workers_.size()) * 1e3 - 1e-6);
                hint->retry_after = std::chrono::milliseconds(static_cast<std::int64_t>(std::clamp(ms, 1.0, 3.6e6)));
                hint->queue_seconds = rate_.seconds_for(static_cast<double>(queued_work_), workers_.size());
            }
            return admission::busy;
        }
        pending_vertices_ += vertices;
        pending_work_ += vertex_lights;
        queued_work_ += vertex_lights;
        ++queued_;
        ++available_;
        const auto deadline = e.deadline;
        if (deadline) ++deadlines_;
        join(e.owner);
        levels_[static_cast<int>(options.priority)].push_back(std::move(e));
        if (deadline) watch(*deadline);
    }
    work_ready_.notify_one();
    return admission::accepted;
}

std::size_t dispatcher::cancel(std::uint64_t owner) {
    if (owner == 0) return 0;
    entry_list finished;
    std::size_t reached = 0;
    {
        std::lock_guard lock(mutex_);
        for (entry_list& level : levels_) {
            for (auto it = level.begin(); it != level.end();) {
                const auto here = it++;
                if (here->owner != owner || here->cancelled) continue;
                ++reached;
                if (here->running) {
                    here->cancelled = true;  // its worker stops it after this slice
                } else {
                    here->error = cancelled_error();
                    ++counters_.cancelled;
                    finish(level, here, finished);
                }
            }
        }
    }
    deliver(finished);
    return reached;
}

void dispatcher::stop() {
    {
        std::lock_guard lock(mutex_);
        stopping_ = true;
    }
    work_ready_.notify_all();
    deadline_ready_.notify_all();
}

void dispatcher::wait_idle() {
    std::unique_lock lock(mutex_);
    idle_.wait(lock, [&] { return entries() == 0 && running_ == 0 && completing_ == 0; });
}

std::size_t dispatcher::queued_jobs() const {
    std::lock_guard lock(mutex_);
    return queued_;
}

std::size_t dispatcher::pending_vertices() const {
    std::lock_guard lock(mutex_);
    return pending_vertices_;
}

dispatch_counters dispatcher::counters() const {
    std::lock_guard lock(mutex_);
    return counters_;
}

double dispatcher::queue_seconds() const {
    std::lock_guard lock(mutex_);
    return rate_.seconds_for(static_cast<double>(queued_work_), workers_.size());
}

double dispatcher::rate() const {
    std::lock_guard lock(mutex_);
    return rate_.per_second();
}

std::size_t dispatcher::entries() const { return levels_[0].size() + levels_[1].size() + levels_[2].size(); }

// Out of its level into `finished` (the lock held): its completion runs in deliver().
void dispatcher::finish(entry_list& level, entry_list::iterator e, entry_list& finished) {
    if (!e->running) --available_;
    if (!e->started) --queued_;
    if (e->deadline) --deadlines_;
    pending_vertices_ -= e->j->mesh.vertex_count;
    pending_work_ -= e->j->mesh.vertex_count * e->weight;
    if (!e->running) queued_work_ -= (e->j->mesh.vertex_count - e->next_vertex) * e->weight;  // never launched
    leave(e->owner);
    ++completing_;
    finished.splice(finished.end(), level, e);
}

// Runs the completions of `finished` (without the lock).
void dispatcher::deliver(entry_list& finished) {
    if (finished.empty()) return;
    const std::size_t n = finished.size();
    for (entry& e : finished) {
        job_outcome o;
        o.colors = std::move(e.colors);
        o.stats = std::move(e.stats);
        o.error = e.error;
        o.job = std::move(e.j);
        e.done(std::move(o));
    }
    finished.clear();
    {
        std::lock_guard lock(mutex_);
        completing_ -= n;
    }
    idle_.notify_all();
    work_ready_.notify_all();  // workers waiting to stop
}

void dispatcher::work_loop(std::size_t device) {
    for (;;) {
        work w;
        bool leave = false;
        {
            std::unique_lock lock(mutex_);
            for (;;) {
                if (deadlines_ != 0) expire(clock_type::now(), w.finished);
                if (available_ != 0 && take_work(lock, w)) break;  // (take_work counted it running)
                if (!w.finished.empty()) break;
                if (stopping_ && entries() == 0) {
                    leave = true;
                    break;
                }
                work_ready_.wait(lock);
            }
        }
        deliver(w.finished);
        if (leave) return;
        if (w.slice != nullptr) {
            // Another worker may take what this one left behind.
            work_ready_.notify_one();
            run_slice(device, w);
        } else if (!w.batch.empty()) {
            work_ready_.notify_one();
            run_batch(device, w);
        }
    }
}

void dispatcher::run_batch(std::size_t device, work& w) {
    const std::string& path = backend_->device(device).path;
    const auto start = clock_type::now();
    std::vector<work_item> items;
    items.reserve(w.batch.size());
    std::exception_ptr error;
    try {
        for (entry& e : w.batch) {
            e.colors = lit_colors::allocate(e.j->scene, e.j->mesh.vertex_count);
            items.push_back(work_item::whole(*e.j, e.colors));
        }
        backend_->run(device, items);
    } catch (...) {
        error = std::current_exception();
    }
    const auto end = clock_type::now();
    std::size_t vertices = 0;
    std::uint64_t vertex_lights = 0;
    for (entry& e : w.batch) {
        vertices += e.j->mesh.vertex_count;
        vertex_lights += e.j->mesh.vertex_count * e.weight;
        e.stats.queue_us = elapsed_us(start - e.enqueued);
        e.stats.compute_us = elapsed_us(end - start);
        e.stats.batch_size = w.batch.size();
        e.stats.device = path;
        e.stats.slices = 1;
        e.error = error;
    }
    {
        std::lock_guard lock(mutex_);
        completing_ += w.batch.size();
        pending_vertices_ -= vertices;
        pending_work_ -= vertex_lights;
        if (!error)
            rate_.observe(static_cast<double>(vertex_lights), std::chrono::duration<double>(end - start).count());
        --running_;
    }
    deliver(w.batch);
}

void dispatcher::run_slice(std::size_t device, work& w) {
    entry& e = *w.slice;  // ours while running: nobody else touches its job, colors or stats
    const auto start = clock_type::now();
    try {
        if (e.colors.front.empty()) e.colors = lit_colors::allocate(e.j->scene, e.j->mesh.vertex_count);
        const work_item item{e.j.get(), &e.colors, w.first, w.count};
        backend_->run(device, std::span<const work_item>(&item, 1));
    } catch (...) {
        e.error = std::current_exception();
    }
    const auto end = clock_type::now();
    e.stats.compute_us += elapsed_us(end - start);
    e.stats.batch_size = 1;
    ++e.stats.slices;
    e.stats.device = backend_->device(device).path;
    entry_list finished;
    {
        std::lock_guard lock(mutex_);
        ++counters_.slices;
        if (!e.error)
            rate_.observe(static_cast<double>(w.count * e.weight), std::chrono::duration<double>(end - start).count());
        e.running = false;
        ++available_;
        e.next_vertex += w.count;
        if (e.deadline) watch(*e.deadline);  // waiting for its next slice, its deadline counts again
        if (e.cancelled && !e.error) {
            e.error = cancelled_error();
            ++counters_.cancelled;
        }
        if (e.error || e.next_vertex >= e.j->mesh.vertex_count) finish(*w.level, w.at, finished);
        --running_;
    }
    deliver(finished);
    work_ready_.notify_one();
    idle_.notify_all();
}

}  // namespace fflight
