// What a worker takes next. Three levels (high, normal, low), each in arrival
// order; across them jobs go by `order` (arrival moved by the priority step,
// so a low job's wait ages it past newer high ones). Small jobs go in batches
// of one batch key; large jobs in slices; when both wait, a slice is followed
// by a batch (so a small job waits about one slice at most), and otherwise
// the one that came first (by order) goes first. Jobs past their deadline
// leave before anything is taken, and at their deadline the deadline thread
// answers them, while the devices are busy.
//
// Fairness between owners (connections): within the level that goes first,
// the owner served the fewest vertices so far goes next (start-time fair
// queuing over vertices, an equivalent of deficit round robin with a quantum
// of one slice): an owner streaming large jobs gets a slice, then the others
// get about as many vertices, in batches capped at one slice's worth while a
// large job waits. An owner that (re)joins starts level with the least served
// one, so it banks no credit for its idle time.
#include <algorithm>
#include <string>

#include "dispatcher_internal.hpp"

namespace fflight {

namespace {

std::string ms(std::chrono::steady_clock::duration d) {
    const double v = std::chrono::duration<double, std::milli>(d).count();
    const std::string s = std::to_string(std::max(v, 0.0));
    return s.substr(0, s.find('.') + 2) + " ms";  // one decimal
}

}  // namespace

void dispatcher::expire(clock_type::time_point now, entry_list& finished) {
    for (entry_list& level : levels_) {
        for (auto it = level.begin(); it != level.end();) {
            const auto here = it++;
            if (here->running || !here->deadline || now < *here->deadline) continue;
            const std::string waited = ms(now - here->received);
            const std::string limit = ms(*here->deadline_after);
            std::string message;
            if (here->started) {
                message = "stopped after " + std::to_string(here->next_vertex) + " of " +
                          std::to_string(here->j->mesh.vertex_count) + " vertices: its deadline of " + limit +
                          " passed (" + waited + " since the server read it)";
            } else {
                message = "waited " + waited + " for the device, past its deadline of " + limit + ": not computed";
                here->stats.queue_us = elapsed_us(now - here->enqueued);
            }
            here->error = std::make_exception_ptr(error(error_code::deadline_exceeded, "", message));
            ++counters_.expired;
            finish(level, here, finished);
        }
    }
}

dispatcher::clock_type::time_point dispatcher::earliest_deadline() const {
    auto earliest = clock_type::time_point::max();
    if (deadlines_ == 0) return earliest;
    for (const entry_list& level : levels_) {
        for (const entry& e : level) {
            if (!e.running && e.deadline) earliest = std::min(earliest, *e.deadline);
        }
    }
    return earliest;
}

void dispatcher::watch(clock_type::time_point deadline) {
    if (deadline < watch_until_) deadline_ready_.notify_one();
}

void dispatcher::watch_loop() {
    std::unique_lock lock(mutex_);
    while (!stopping_) {
        entry_list finished;
        if (deadlines_ != 0) expire(clock_type::now(), finished);
        if (!finished.empty()) {
            lock.unlock();
            deliver(finished);
            lock.lock();
            continue;
        }
        // Until the earliest deadline of what waits (a running slice's job is
        // watched again when its slice ends), or until an earlier one arrives.
        watch_until_ = earliest_deadline();
        if (watch_until_ == clock_type::time_point::max()) {
            deadline_ready_.wait(lock);
        } else {
            deadline_ready_.wait_until(lock, watch_until_);
        }
        watch_until_ = clock_type::time_point::min();
    }
}

void dispatcher::join(std::uint64_t owner) {
    const auto [it, fresh] = owners_.try_emplace(owner);
    if (fresh) {
        // Level with the least served of those with work: a newcomer (or a
        // connection back after a pause) gets its share from now on, no credit
        // for the time it had nothing queued, and takes nobody's share away.
        bool any = false;
        for (const auto& [o, share] : owners_) {
            if (o == owner) continue;
            it->second.served = any ? std::min(it->second.served, share.served) : share.served;
            any = true;
        }
    }
    ++it->second.entries;
}

void dispatcher::leave(std::uint64_t owner) {
    const auto it = owners_.find(owner);
    if (it != owners_.end() && --it->second.entries == 0) owners_.erase(it);
}

bool dispatcher::take_work(std::unique_lock<std::mutex>& lock, work& w) {
    // The level: the one whose first job not on a device comes first by order
    // (priority first, with aging).
    entry_list* level = nullptr;
    clock_type::time_point first_order;
    bool large_waiting = false;  // a large job not on a device, at any level
    for (entry_list& l : levels_) {
        bool seen = false;
        for (const entry& e : l) {
            if (e.running) continue;
            if (!seen && (level == nullptr || e.order < first_order)) level = &l, first_order = e.order;
            seen = true;
            if (e.large) {
                large_waiting = true;
                break;
            }
        }
    }
    if (level == nullptr) return false;
    // The owner: of those with a job in that level, the one served the fewest
    // vertices (ties: the one whose last turn is oldest, then the one whose
    // job came first).
    std::uint64_t owner = 0;
    if (owners_.size() > 1) {
        const owner_share* least = nullptr;
        for (const entry& e : *level) {
            if (e.running) continue;
            const owner_share& share = owners_.at(e.owner);
            if (least == nullptr || share.served < least->served ||
                (share.served == least->served && share.last_turn < least->last_turn))
                least = &share, owner = e.owner;
        }
    } else {
        owner = owners_.begin()->first;
    }
    // That owner's first small job and first large one in the level.
    entry_list::iterator small, large;
    bool have_small = false, have_large = false;
    for (auto it = level->begin(); it != level->end() && !(have_small && have_large); ++it) {
        if (it->running || it->owner != owner) continue;
        if (!it->large && !have_small) have_small = true, small = it;
        if (it->large && !have_large) have_large = true, large = it;
    }
    owner_share& share = owners_.at(owner);
    share.last_turn = ++turns_;
    const bool batch = !have_large || (have_small && (share.last_was_slice || small->order <= large->order));
    share.last_was_slice = !batch;
    // Running from here on: a batch still filling (take_batch waits with the
    // lock released) has left the levels, and wait_idle() must not see it as done.
    ++running_;
    if (batch) {
        // While a large job waits, a batch is one slice's worth of vertices
        // (a turn), so neither side takes more than its share in one launch.
        const std::size_t cap = large_waiting && owners_.size() > 1 ? slice_ : limits_.max_batch_vertices;
        take_batch(lock, small, *level, w, std::max<std::size_t>(1, std::min(cap, limits_.max_batch_vertices)));
        return true;
    }
    entry& e = *large;
    e.running = true;
    --available_;
    if (!e.started) {
        e.started = true;
        --queued_;
        e.stats.queue_us = elapsed_us(clock_type::now() - e.enqueued);
    }
    w.slice = &e;
    w.level = level;
    w.at = large;
    w.first = e.next_vertex;
    w.count = std::min(slice_, e.j->mesh.vertex_count - e.next_vertex);
    share.served += w.count;
    queued_work_ -= w.count * e.weight;
    return true;
}

// `first` and the compatible small jobs behind it (by order, across the
// levels, up to `max_vertices`), waiting up to max_queue_delay from its
// arrival for the batch to fill. Each job is charged to its owner.
void dispatcher::take_batch(std::unique_lock<std::mutex>& lock, entry_list::iterator first, entry_list& level, work& w,
                            std::size_t max_vertices) {
    auto take = [&](entry_list& from, entry_list::iterator it) {
        --available_;
        --queued_;
        if (it->deadline) --deadlines_;
        it->deadline.reset();
        owners_.at(it->owner).served += it->j->mesh.vertex_count;
        queued_work_ -= it->j->mesh.vertex_count * it->weight;
        leave(it->owner);
        w.batch.splice(w.batch.end(), from, it);
    };
    const unsigned key = first->key;
    const auto fill_by = first->enqueued + limits_.max_queue_delay;
    std::size_t vertices = first->j->mesh.vertex_count;
    take(level, first);
    for (;;) {
        entry_list::iterator at[3];
        for (int l = 0; l < 3; ++l) at[l] = levels_[l].begin();
        while (w.batch.size() < limits_.max_batch_jobs) {
            int best = -1;
            for (int l = 0; l < 3; ++l) {
                while (at[l] != levels_[l].end() && (at[l]->running || at[l]->large || at[l]->key != key)) ++at[l];
                if (at[l] != levels_[l].end() && (best < 0 || at[l]->order < at[best]->order)) best = l;
            }
            if (best < 0) break;
            const auto it = at[best]++;
            const std::size_t n = it->j->mesh.vertex_count;
            if (vertices + n <= max_vertices) {
                vertices += n;
                take(levels_[best], it);
            }
        }
        const bool full = w.batch.size() >= limits_.max_batch_jobs || vertices >= max_vertices;
        if (full || stopping_ || clock_type::now() >= fill_by) return;
        work_ready_.wait_until(lock, fill_by);
    }
}

}  // namespace fflight
