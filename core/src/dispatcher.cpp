// The dispatcher's public face and its workers; what a worker takes next is
// in dispatcher_schedule.cpp.
#include <algorithm>

#include "dispatcher_internal.hpp"

namespace fflight {

dispatcher::dispatcher(std::unique_ptr<compute_backend> backend, dispatch_limits limits)
    : backend_(std::move(backend)), limits_(limits) {
    std::size_t width = 1;
    for (std::size_t d = 0; d < backend_->device_count(); ++d) {
        width = std::max<std::size_t>(width, backend_->device(d).vector_width);
    }
    // Slices on vector boundaries: each is lit in place, and no two of them
    // share a chunk of the kernel.
    slice_ = (std::max<std::size_t>(limits_.slice_vertices, 1) + width - 1) / width * width;
    for (std::size_t d = 0; d < backend_->device_count(); ++d) {
        workers_.emplace_back([this, d] { work_loop(d); });
    }
}

dispatcher::~dispatcher() {
    stop();
    for (auto& t : workers_) t.join();
}

dispatcher::admission dispatcher::submit(std::unique_ptr<job> j, job_completion done, submit_options options) {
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
    e.j = std::move(j);
    e.done = std::move(done);
    {
        std::lock_guard lock(mutex_);
        if (stopping_) return admission::stopped;
        // A job bigger than the vertex budget is admitted only into an empty
        // pipeline, so it can run at all.
        const bool over_budget = pending_vertices_ + vertices > limits_.max_pending_vertices && pending_vertices_ != 0;
        if (queued_ >= limits_.max_queued_jobs || over_budget) return admission::busy;
        pending_vertices_ += vertices;
        ++queued_;
        ++available_;
        if (e.deadline) ++deadlines_;
        join(e.owner);
        levels_[static_cast<int>(options.priority)].push_back(std::move(e));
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

std::size_t dispatcher::entries() const { return levels_[0].size() + levels_[1].size() + levels_[2].size(); }

// Out of its level into `finished` (the lock held): its completion runs in deliver().
void dispatcher::finish(entry_list& level, entry_list::iterator e, entry_list& finished) {
    if (!e->running) --available_;
    if (!e->started) --queued_;
    if (e->deadline) --deadlines_;
    pending_vertices_ -= e->j->mesh.vertex_count;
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
                if (available_ != 0 && take_work(lock, w)) {
                    ++running_;
                    break;
                }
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
    for (entry& e : w.batch) {
        vertices += e.j->mesh.vertex_count;
        e.stats = {elapsed_us(start - e.enqueued), elapsed_us(end - start), w.batch.size(), path, 1};
        e.error = error;
    }
    {
        std::lock_guard lock(mutex_);
        completing_ += w.batch.size();
        pending_vertices_ -= vertices;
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
        e.running = false;
        ++available_;
        e.next_vertex += w.count;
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
