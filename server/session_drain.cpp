// session_drain: the finish state and the lingering close.
#include "session_drain.hpp"

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/experimental/awaitable_operators.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/use_awaitable.hpp>

namespace fflight::server {

namespace asio = boost::asio;
using namespace asio::experimental::awaitable_operators;

bool session_drain::close() {
    if (closed()) return false;
    life_ = lifecycle::closed;
    return true;
}

void session_drain::finish(std::size_t waiting, clock_type::time_point give_up) {
    if (life_ == lifecycle::open) life_ = lifecycle::finishing;
    finish_at_ = received_ + waiting;
    give_up_ = give_up;
}

void session_drain::linger_close(tcp::socket& socket, std::chrono::steady_clock::duration linger_for,
                                 std::shared_ptr<void> owner) {
    // Closing over unread bytes would make the kernel reset the connection
    // and discard answers it has not delivered yet (a drain under load would
    // lose answered jobs).
    boost::system::error_code ec;
    socket.shutdown(tcp::socket::shutdown_send, ec);
    socket.cancel(ec);  // the reader's pending read
    asio::co_spawn(socket.get_executor(), linger(socket, linger_for, std::move(owner)), asio::detached);
}

asio::awaitable<void> session_drain::linger(tcp::socket& socket, std::chrono::steady_clock::duration linger_for,
                                            [[maybe_unused]] std::shared_ptr<void> owner) {
    constexpr auto use_tuple = asio::as_tuple(asio::use_awaitable);
    asio::steady_timer timer(socket.get_executor(), linger_for);
    char sink[16384];
    for (;;) {
        auto r = co_await (socket.async_read_some(asio::buffer(sink), use_tuple) || timer.async_wait(use_tuple));
        if (r.index() == 1 || std::get<0>(std::get<0>(r))) break;  // the time is up, or the client is gone
    }
    boost::system::error_code ec;
    socket.close(ec);
}

}  // namespace fflight::server
