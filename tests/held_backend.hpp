// A compute backend for the scheduling tests (the dispatcher, the request
// handler), with their jobs and outcomes: it records each launch (its items: the job's vertex count, the
// first vertex, the count), can be held (a launch waits until released) or
// made to fail, and writes each job's vertex count as its first color
// (float32, on the item that starts at vertex 0). So every order a test looks
// at is deterministic: launches and completions, never durations.
#pragma once

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "fflight/compute_backend.hpp"
#include "fflight/dispatcher.hpp"

namespace fflight::test {

class held_backend final : public compute_backend {
  public:
    struct item {
        std::size_t job_vertices, first, count;
        bool operator==(const item&) const = default;
    };

    // `devices` devices, their paths "fake:0", "fake:1", ...
    explicit held_backend(std::size_t devices = 1) {
        for (std::size_t d = 0; d < devices; ++d) devices_.push_back({"fake", "fake:" + std::to_string(d), 1, 1});
    }

    std::size_t device_count() const override { return devices_.size(); }
    const device_description& device(std::size_t index) const override { return devices_.at(index); }
    // 8-bit and float colors never share a launch, as in the engine.
    unsigned batch_key(const job& j) const override { return j.scene.output.format == color_format::unorm8 ? 1 : 0; }

    using compute_backend::run;
    void run(std::size_t, std::span<const work_item> items) override {
        std::unique_lock lock(mutex_);
        std::vector<item> launch;
        for (const work_item& w : items) launch.push_back({w.j->mesh.vertex_count, w.first, w.count});
        launches_.push_back(launch);
        items_ += items.size();
        ++running_;
        changed_.notify_all();
        changed_.wait(lock, [&] { return !held_; });
        --running_;
        if (fail_) throw std::runtime_error("the fake device failed");
        for (const work_item& w : items) {
            if (w.out->format == color_format::float32 && w.first == 0)
                w.out->front.as<float>()[0] = static_cast<float>(w.j->mesh.vertex_count);
        }
    }

    void hold() {
        std::lock_guard lock(mutex_);
        held_ = true;
    }
    void release() {
        std::lock_guard lock(mutex_);
        held_ = false;
        changed_.notify_all();
    }
    void fail() { fail_ = true; }

    // Waits until `n` launches are running at once (held).
    void wait_running(std::size_t n) {
        std::unique_lock lock(mutex_);
        changed_.wait(lock, [&] { return running_ >= n; });
    }
    // Waits until the `n`th launch has started.
    void wait_launches(std::size_t n) {
        std::unique_lock lock(mutex_);
        changed_.wait(lock, [&] { return launches_.size() >= n; });
    }
    // Waits until `n` items (jobs or slices) have started, over all launches.
    void wait_items(std::size_t n) {
        std::unique_lock lock(mutex_);
        changed_.wait(lock, [&] { return items_ >= n; });
    }

    std::vector<std::vector<item>> launches() {
        std::lock_guard lock(mutex_);
        return launches_;
    }
    // Each launch's item counts (vertices lit per job or slice).
    std::vector<std::vector<std::size_t>> batches() {
        std::vector<std::vector<std::size_t>> out;
        for (const auto& l : launches()) {
            out.emplace_back();
            for (const item& i : l) out.back().push_back(i.count);
        }
        return out;
    }
    // The vertex counts of the jobs launched, in launch order (a job once per item).
    std::vector<std::size_t> launched_jobs() {
        std::vector<std::size_t> out;
        for (const auto& l : launches())
            for (const item& i : l) out.push_back(i.job_vertices);
        return out;
    }

  private:
    std::vector<device_description> devices_;
    std::mutex mutex_;
    std::condition_variable changed_;
    bool held_ = false;
    std::atomic<bool> fail_{false};
    std::size_t running_ = 0;
    std::size_t items_ = 0;
    std::vector<std::vector<item>> launches_;
};

// A job of `vertices` vertices (no normals) and colors of `format`.
inline std::unique_ptr<job> make_job(std::size_t vertices, color_format format = color_format::float32) {
    auto j = std::make_unique<job>();
    j->mesh = mesh::allocate(vertices, false);
    j->scene.output.format = format;
    return j;
}

// The outcomes the completions received, in completion order. Declare it
// before the dispatcher: its workers must be gone before it is.
struct outcomes {
    std::mutex mutex;
    std::vector<job_outcome> list;
    job_completion completion() {
        return [this](job_outcome&& o) {
            std::lock_guard lock(mutex);
            list.push_back(std::move(o));
        };
    }
    // Each outcome's job's vertex count, in completion order.
    std::vector<std::size_t> order() {
        std::lock_guard lock(mutex);
        std::vector<std::size_t> out;
        for (const job_outcome& o : list) out.push_back(o.job->mesh.vertex_count);
        return out;
    }
    const job_outcome& of(std::size_t vertices) {
        std::lock_guard lock(mutex);
        for (const job_outcome& o : list)
            if (o.job->mesh.vertex_count == vertices) return o;
        throw std::logic_error("no outcome for the job of " + std::to_string(vertices) + " vertices");
    }
};

}  // namespace fflight::test
