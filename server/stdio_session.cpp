#include "stdio_session.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <map>
#include <mutex>
#include <string>

#include <unistd.h>

#include "fflight/frame_reader.hpp"
#include "metrics.hpp"
#include "session.hpp"

namespace fflight::server {
namespace {

using clock_type = std::chrono::steady_clock;

// Standard input, buffered for the frame reader.
class input {
  public:
    explicit input(metrics& counters) : counters_(counters) {}

    std::string_view unread() const { return std::string_view(buffer_).substr(begin_); }
    bool at_end() const { return ended_; }
    void consume(std::size_t n) { begin_ += n; }

    // Reads until `bytes` are unread or the input ends.
    void fill(std::size_t bytes) {
        if (begin_ > 0 && (begin_ == buffer_.size() || begin_ >= buffer_.size() / 2)) {
            buffer_.erase(0, begin_);
            begin_ = 0;
        }
        char chunk[65536];
        while (!ended_ && buffer_.size() - begin_ < bytes) {
            const ssize_t n = ::read(STDIN_FILENO, chunk, sizeof chunk);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) {
                ended_ = true;
                break;
            }
            buffer_.append(chunk, static_cast<std::size_t>(n));
            counters_.add_bytes_in(static_cast<std::size_t>(n));
        }
    }
    // Takes `bytes` into `dst` (a binary frame's section); false if the input ends first.
    bool take(std::span<std::byte> dst) {
        fill(dst.size());
        if (unread().size() < dst.size()) return false;
        if (!dst.empty()) std::memcpy(dst.data(), buffer_.data() + begin_, dst.size());
        begin_ += dst.size();
        return true;
    }
    bool skip(std::uint64_t bytes) {
        while (bytes > 0) {
            fill(1);
            if (unread().empty()) return false;
            const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(bytes, unread().size()));
            begin_ += n;
            bytes -= n;
        }
        return true;
    }

  private:
    metrics& counters_;
    std::string buffer_;
    std::size_t begin_ = 0;
    bool ended_ = false;
};

// The answers, written in the order of their requests.
class ordered_output {
  public:
    ordered_output(metrics& counters, std::size_t max_in_flight) : counters_(counters), max_(max_in_flight) {}

    // Waits for room (--max-in-flight), then numbers the next request.
    std::uint64_t admit() {
        std::unique_lock lock(mutex_);
        changed_.wait(lock, [&] { return next_ - written_ < max_; });
        return next_++;
    }
    void answer(std::uint64_t seq, wire_encoding encoding, response&& r, clock_type::time_point received) {
        record_response(counters_, r, std::chrono::duration<double>(clock_type::now() - received).count());
        std::string bytes;
        if (encoding == wire_encoding::json) {
            bytes = encode_json_response(r);
        } else {
            const binary_message m = encode_binary_response(r);
            bytes = m.head;
            for (const auto& s : m.sections) bytes.append(reinterpret_cast<const char*>(s.data()), s.size());
        }
        std::lock_guard lock(mutex_);
        ready_.emplace(seq, std::move(bytes));
        while (!ready_.empty() && ready_.begin()->first == written_) {
            const std::string& out = ready_.begin()->second;
            std::fwrite(out.data(), 1, out.size(), stdout);
            counters_.add_bytes_out(out.size());
            ready_.erase(ready_.begin());
            ++written_;
        }
        std::fflush(stdout);
        changed_.notify_all();
    }
    void wait_until_done() {
        std::unique_lock lock(mutex_);
        changed_.wait(lock, [&] { return written_ == next_; });
    }

  private:
    metrics& counters_;
    const std::size_t max_;
    std::mutex mutex_;
    std::condition_variable changed_;
    std::uint64_t next_ = 0, written_ = 0;        // requests numbered, answers written
    std::map<std::uint64_t, std::string> ready_;  // answers waiting for the ones before them
};

}  // namespace

int run_stdio(request_handler& handler, const config& c) {
    // The same counters as the TCP server's, for the `stats` op.
    metrics counters;
    attach_metrics(counters, handler);
    input in(counters);
    ordered_output out(counters, c.max_in_flight);
    frame_reader reader(message_limits(c, handler));

    auto reply = [&out](std::uint64_t seq, wire_encoding encoding) {
        return [&out, seq, encoding, received = clock_type::now()](response&& r) {
            out.answer(seq, encoding, std::move(r), received);
        };
    };
    for (bool more = true; more;) {
        frame_reader::step s = reader.next(in.unread(), in.at_end());
        in.consume(s.consumed);
        switch (s.what) {
            case frame_reader::action::need:
                in.fill(s.need);
                break;
            case frame_reader::action::reserve:
                break;  // no receive budget here: one client, and --max-in-flight
            case frame_reader::action::line:
                handler.handle_json(s.line, {delivery::text::plain}, reply(out.admit(), wire_encoding::json));
                break;
            case frame_reader::action::frame: {
                binary_request_frame f = std::move(*s.frame);
                for (const auto& target : f.targets()) more = more && in.take(target);
                if (more)
                    handler.handle_binary(f.envelope, std::move(f.mesh), reply(out.admit(), wire_encoding::binary));
                break;
            }
            case frame_reader::action::refuse:
                reply(out.admit(), s.encoding)(request_handler::failure(s.id, *s.refusal));
                more = !s.last && in.skip(s.skip);
                break;
            case frame_reader::action::end:
            case frame_reader::action::fail:
                more = false;
                break;
        }
    }
    out.wait_until_done();
    handler.set_stats_source({});  // `counters` goes out of scope
    return 0;
}

}  // namespace fflight::server
