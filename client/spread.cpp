// fflight light over several servers: chunks handed out from one queue to a
// thread per connection, each with one chunk in flight (with two or more
// connections per server, a server always has the next chunk queued while
// it computes one). A blocking connection per thread keeps the exchange
// simple and needs no locking inside a connection.
#include "spread.hpp"

#include <algorithm>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

#include "fflight/error.hpp"
#include "fflight/job_codec.hpp"

namespace fflight::client {

std::size_t spread_report::resent() const {
    std::size_t n = 0;
    for (const auto& s : servers) n += s.resent;
    return n;
}

std::vector<chunk_range> chunk_ranges(std::size_t vertices, std::size_t chunk_vertices) {
    if (chunk_vertices == 0) throw std::invalid_argument("chunk_ranges: chunk_vertices is 0");
    std::vector<chunk_range> r;
    for (std::size_t first = 0; first < vertices; first += chunk_vertices)
        r.push_back({first, std::min(chunk_vertices, vertices - first)});
    if (r.empty()) r.push_back({0, 0});  // an empty mesh is one (empty) job
    return r;
}

job chunk_job(const job& whole, chunk_range range) {
    job j;
    j.scene = whole.scene;
    j.mesh = mesh::allocate(range.count, whole.mesh.has_colors);
    const auto copy = [&](float* dst, const float* src, std::size_t per_vertex) {
        if (range.count) std::memcpy(dst, src + range.first * per_vertex, range.count * per_vertex * sizeof(float));
    };
    copy(j.mesh.position_data(), whole.mesh.position_data(), 3);
    copy(j.mesh.normal_data(), whole.mesh.normal_data(), 3);
    if (whole.mesh.has_colors) copy(j.mesh.color_data(), whole.mesh.color_data(), 4);
    return j;
}

namespace {

// A chunk's colors into the whole job's buffers at its first vertex; an output the chunk lacks is
// absent from the whole too (the scene decides, and it is the same for every chunk).
void place(lit_colors& whole, const lit_colors& part, chunk_range range) {
    const std::size_t bpv = lit_colors::bytes_per_vertex(whole.format);
    const auto put = [&](host_buffer& dst, const host_buffer& src, const char* name) {
        if (dst.empty()) return;
        if (src.size() < range.count * bpv)
            throw std::runtime_error(std::string("a chunk's answer has no ") + name + " colors for its " +
                                     std::to_string(range.count) + " vertices");
        if (range.count) std::memcpy(dst.data() + range.first * bpv, src.data(), range.count * bpv);
    };
    if (part.format != whole.format) throw std::runtime_error("a chunk's answer has another color format");
    put(whole.front, part.front, "front");
    put(whole.back, part.back, "back");
    put(whole.front_secondary, part.front_secondary, "front secondary");
    put(whole.back_secondary, part.back_secondary, "back secondary");
}

class spreader {
  public:
    spreader(const job& whole, const spread_options& o, spread_report& report, const spread_observer& observer)
        : whole_(whole), o_(o), report_(report), observer_(observer) {
        ranges_ = chunk_ranges(whole.mesh.vertex_count, o.chunk_vertices);
        for (std::size_t k = 0; k < ranges_.size(); ++k) queue_.push_back(k);
        result_ = lit_colors::allocate(whole.scene, whole.mesh.vertex_count);
        report_ = {};
        report_.chunks = ranges_.size();
        report_.chunk_vertices = o.chunk_vertices;
        for (const auto& s : o.servers) {
            spread_server_report r;
            r.server = s.to_string();
            report_.servers.push_back(r);
        }
        in_flight_.assign(o.servers.size(), 0);
        failing_since_.assign(o.servers.size(), std::nullopt);
    }

    lit_colors run() {
        std::vector<std::thread> threads;
        const std::size_t per = std::max<std::size_t>(1, o_.connections_per_server);
        for (std::size_t s = 0; s < o_.servers.size(); ++s)
            for (std::size_t c = 0; c < per; ++c) threads.emplace_back([this, s] { worker(s); });
        for (auto& t : threads) t.join();
        if (fatal_) throw std::runtime_error(*fatal_);
        if (done_ < ranges_.size()) {
            std::string why;
            for (const auto& s : report_.servers) why += (why.empty() ? "" : "; ") + s.server + ": " + s.failure;
            throw std::runtime_error("every server failed before the job was done (" + std::to_string(done_) + " of " +
                                     std::to_string(ranges_.size()) + " chunks lit): " + why);
        }
        return std::move(result_);
    }

  private:
    // The next chunk for server s, waiting while others are in flight (they may come back); none
    // when all are done, the job failed or s was dropped.
    std::optional<std::size_t> take(std::size_t s) {
        std::unique_lock lock(mutex_);
        changed_.wait(lock, [&] { return !queue_.empty() || finished_locked() || report_.servers[s].failed; });
        if (!queue_.empty() && !finished_locked() && !report_.servers[s].failed) {
            const std::size_t k = queue_.front();
            queue_.pop_front();
            ++in_flight_[s];
            return k;
        }
        return std::nullopt;
    }

    // Whether nothing more can happen: all done, a fatal error, or no live server and nothing out.
    bool finished_locked() const {
        if (fatal_ || done_ == ranges_.size()) return true;
        const bool any_live =
            std::any_of(report_.servers.begin(), report_.servers.end(), [](const auto& s) { return !s.failed; });
        return !any_live;
    }

    void give_back(std::size_t s, std::size_t k, bool resent) {
        {
            std::lock_guard lock(mutex_);
            --in_flight_[s];
            queue_.push_front(k);
            if (resent) ++report_.servers[s].resent;
        }
        changed_.notify_all();
    }

    void drop_server(std::size_t s, const std::string& why) {
        {
            std::lock_guard lock(mutex_);
            auto& r = report_.servers[s];
            if (!r.failed) {
                r.failed = true;
                r.failure = why;
            }
        }
        changed_.notify_all();
    }

    // A connection of server s broke, did not open, or was answered unavailable: its chunk k goes
    // back; the server is dropped once it has failed for the retry window, otherwise the worker
    // pauses (longer each time, and no longer than until the job is over) and reconnects. Whether
    // to go on.
    bool connection_failed(std::size_t s, std::size_t k, bool sent, const std::string& why, int& attempt) {
        give_back(s, k, sent);
        const auto now = std::chrono::steady_clock::now();
        std::unique_lock lock(mutex_);
        auto& r = report_.servers[s];
        ++r.failures;
        r.failure = why;
        if (!failing_since_[s]) failing_since_[s] = now;
        if (now - *failing_since_[s] >= o_.retry_window) {
            lock.unlock();
            drop_server(s, why);
            return false;
        }
        const auto pause = std::chrono::milliseconds(50) * (1 << std::min(attempt++, 5));
        changed_.wait_for(lock, pause, [&] { return finished_locked(); });
        return !finished_locked();
    }

    void finish(std::size_t s, std::size_t k, lit_colors colors) {
        place(result_, colors, ranges_[k]);  // chunks are disjoint: no lock needed for the copy
        {
            std::lock_guard lock(mutex_);
            --in_flight_[s];
            ++done_;
            failing_since_[s].reset();
            vertices_done_ += ranges_[k].count;
            ++report_.servers[s].chunks;
            report_.servers[s].vertices += ranges_[k].count;
            if (observer_) {
                spread_progress p{done_, ranges_.size(), vertices_done_, whole_.mesh.vertex_count, in_flight_};
                observer_(p);
            }
        }
        changed_.notify_all();
    }

    void fail_job(const std::string& why) {
        {
            std::lock_guard lock(mutex_);
            if (!fatal_) fatal_ = why;
        }
        changed_.notify_all();
    }

    void worker(std::size_t s) {
        const server_address& address = o_.servers[s];
        const std::string name = address.to_string();
        connection c;
        bool open = false;
        int attempt = 0;  // failures in a row, for the pause
        std::uint64_t next_id = 1;
        while (const auto k = take(s)) {
            bool sent = false;  // whether the chunk went out (a failure before is no resend)
            try {
                if (!open) {
                    c = connection::open(address, o_.connect_timeout);
                    open = true;
                }
                sent = true;
                const job part = chunk_job(whole_, ranges_[*k]);
                const std::string id = request_id(next_id++);
                if (o_.binary)
                    c.send(encode_binary_request(id, part, o_.token), o_.timeout);
                else
                    c.send(encode_json_request(id, part, o_.token), o_.timeout);
                raw_message raw = c.receive_raw(o_.timeout);
                response r = raw.encoding == wire_encoding::json
                                 ? decode_json_response(raw.text)
                                 : decode_binary_response(raw.text, std::move(raw.colors));
                if (r.ok && r.colors) {
                    finish(s, *k, std::move(*r.colors));
                    attempt = 0;
                    continue;
                }
                const std::string what = name + " answered " + std::string(to_string(r.code)) + ": " +
                                         (r.field.empty() ? "" : r.field + ": ") + r.message;
                if (r.ok) {
                    give_back(s, *k, true);
                    drop_server(s, name + " answered without colors");
                } else if (r.code == error_code::busy) {
                    {
                        std::lock_guard lock(mutex_);
                        ++report_.servers[s].busy;
                    }
                    give_back(s, *k, false);
                    std::this_thread::sleep_for(std::chrono::milliseconds(20));
                } else if (r.code == error_code::unavailable) {
                    // Draining or not ready yet: another connection (through a balancer, another
                    // replica) may take it.
                    c.close();
                    open = false;
                    if (!connection_failed(s, *k, false, what, attempt)) return;
                } else if (r.code == error_code::internal) {
                    give_back(s, *k, true);
                    drop_server(s, what);
                } else {
                    give_back(s, *k, false);
                    fail_job("chunk " + std::to_string(*k) + " (vertices " + std::to_string(ranges_[*k].first) +
                             " to " + std::to_string(ranges_[*k].first + ranges_[*k].count) + "): " + what);
                }
            } catch (const std::exception& e) {
                // The connection broke (or never opened): its chunk goes to any server, this one
                // reconnects or, failing for too long, is dropped.
                c.close();
                open = false;
                if (!connection_failed(s, *k, sent, e.what(), attempt)) return;
            }
        }
    }

    const job& whole_;
    const spread_options& o_;
    spread_report& report_;
    const spread_observer& observer_;
    std::vector<chunk_range> ranges_;
    lit_colors result_;

    std::mutex mutex_;
    std::condition_variable changed_;
    std::deque<std::size_t> queue_;
    std::vector<std::size_t> in_flight_;
    std::vector<std::optional<std::chrono::steady_clock::time_point>> failing_since_;  // by server
    std::size_t done_ = 0, vertices_done_ = 0;
    std::optional<std::string> fatal_;
};

}  // namespace

lit_colors light_spread(const job& whole, const spread_options& options, spread_report& report,
                        const spread_observer& observer) {
    if (options.servers.empty()) throw std::invalid_argument("light_spread: no servers");
    return spreader(whole, options, report, observer).run();
}

}  // namespace fflight::client
