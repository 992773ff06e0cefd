// watchdog: the loop that wakes at the nearest deadline.
#include "watchdog.hpp"

#include <algorithm>

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/use_awaitable.hpp>

namespace fflight::server {

namespace asio = boost::asio;

watchdog::watchdog(const asio::any_io_executor& executor, const config& cfg) : cfg_(cfg), timer_(executor) {}

void watchdog::stop() {
    stopped_ = true;
    timer_.cancel();
}

// Closes the connection when a read outlives its deadline (a client that
// trickles a message in, or says nothing, does not hold a connection) or a
// write outlives the write timeout (a client that does not take its answers).
//
// Nothing re-arms the timer as reads and writes come and go (a cancel and a
// wake-up per read and per write cost more than the rest of a small job's
// reading): it wakes at the nearest deadline, but at least every `tick`, the
// shortest timeout, and looks again. Every deadline set after the timer is
// armed is an event then or later plus a timeout of at least `tick`, so none
// can fall before the timer's wake-up.
asio::awaitable<void> watchdog::run(std::function<deadline()> read_deadline, std::function<void(const char*)> expire) {
    const auto tick = std::max<clock_type::duration>(
        std::min({cfg_.read_timeout, cfg_.idle_timeout, cfg_.write_timeout}), std::chrono::milliseconds(10));
    while (!stopped_) {
        const auto now = clock_type::now();
        const deadline read = reading_ ? read_deadline() : deadline{};
        const auto write_due = writing_ ? write_start_ + cfg_.write_timeout : clock_type::time_point::max();
        if (now >= read.at || now >= write_due) {
            timed_out_ = true;
            expire(now >= write_due ? "write timeout" : read.what);
            break;
        }
        timer_.expires_at(std::min({read.at, write_due, now + tick}));
        co_await timer_.async_wait(asio::as_tuple(asio::use_awaitable));
    }
}

}  // namespace fflight::server
