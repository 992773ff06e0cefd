// What a worker takes next. Three levels (high, normal, low), each in arrival
// order; across them jobs go by `order` (arrival moved by the priority step,
// so a low job's wait ages it past newer high ones). Small jobs go in batches
// of one batch key; large jobs in slices; when both wait, a slice is followed
// by a batch (so a small job waits about one slice at most), and otherwise
// the one that came first (by order) goes first. Jobs past their deadline
// leave before anything is taken.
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

bool dispatcher::take_work(std::unique_lock<std::mutex>& lock, work& w) {
    // Each level's first small job and first large one not on a device.
    entry_list::iterator small, large;
    entry_list *small_level = nullptr, *large_level = nullptr;
    for (entry_list& level : levels_) {
        bool have_small = false, have_large = false;
        for (auto it = level.begin(); it != level.end() && !(have_small && have_large); ++it) {
            if (it->running) continue;
            if (!it->large && !have_small) {
                have_small = true;
                if (small_level == nullptr || it->order < small->order) small = it, small_level = &level;
            } else if (it->large && !have_large) {
                have_large = true;
                if (large_level == nullptr || it->order < large->order) large = it, large_level = &level;
            }
        }
    }
    if (small_level == nullptr && large_level == nullptr) return false;
    const bool batch =
        large_level == nullptr || (small_level != nullptr && (last_was_slice_ || small->order <= large->order));
    last_was_slice_ = !batch;
    if (batch) {
        take_batch(lock, small, *small_level, w);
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
    w.level = large_level;
    w.at = large;
    w.first = e.next_vertex;
    w.count = std::min(slice_, e.j->mesh.vertex_count - e.next_vertex);
    return true;
}

// `first` and the compatible small jobs behind it (by order, across the
// levels), waiting up to max_queue_delay from its arrival for the batch to fill.
void dispatcher::take_batch(std::unique_lock<std::mutex>& lock, entry_list::iterator first, entry_list& level,
                            work& w) {
    auto take = [&](entry_list& from, entry_list::iterator it) {
        --available_;
        --queued_;
        if (it->deadline) --deadlines_;
        it->deadline.reset();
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
            if (vertices + n <= limits_.max_batch_vertices) {
                vertices += n;
                take(levels_[best], it);
            }
        }
        const bool full = w.batch.size() >= limits_.max_batch_jobs || vertices >= limits_.max_batch_vertices;
        if (full || stopping_ || clock_type::now() >= fill_by) return;
        work_ready_.wait_until(lock, fill_by);
    }
}

}  // namespace fflight
