// A connection's watchdog: one timer for the read and write deadlines,
// which nothing re-arms as reads and writes come and go. The session tells
// it when a read or a write starts and ends; it wakes at the nearest
// deadline (at least every shortest timeout) and, when the pending read or
// write has outlived its deadline, says so to the session, which closes.
#pragma once

#include <chrono>
#include <functional>

#include <boost/asio/any_io_executor.hpp>
#include <boost/asio/awaitable.hpp>
#include <boost/asio/steady_timer.hpp>

#include "config.hpp"

namespace fflight::server {

class watchdog {
  public:
    using clock_type = std::chrono::steady_clock;
    // When the pending read must be done, and what outliving it is called.
    struct deadline {
        clock_type::time_point at = clock_type::time_point::max();
        const char* what = "";
    };

    watchdog(const boost::asio::any_io_executor& executor, const config& cfg);

    void read_started() { reading_ = true; }
    void read_ended() { reading_ = false; }
    // A read is pending: the watchdog may end it.
    bool reading() const { return reading_; }
    void write_started() {
        writing_ = true;
        write_start_ = clock_type::now();
    }
    void write_ended() { writing_ = false; }
    // The watchdog ended the connection: what was pending failed by timing out.
    bool timed_out() const { return timed_out_; }

    // Watches until stop() or a deadline passes; then calls `expire` with
    // what timed out. `read_deadline` is asked at every wake-up (it moves
    // with the connection's state while a read is pending).
    boost::asio::awaitable<void> run(std::function<deadline()> read_deadline, std::function<void(const char*)> expire);
    // The connection is closed: run() ends.
    void stop();

  private:
    const config& cfg_;
    boost::asio::steady_timer timer_;
    bool stopped_ = false;
    bool reading_ = false;
    bool writing_ = false;  // a write is pending, since write_start_
    clock_type::time_point write_start_{};
    bool timed_out_ = false;
};

}  // namespace fflight::server
