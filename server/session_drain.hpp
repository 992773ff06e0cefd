// How a connection ends, the session's part of a drain: closed at once (a
// failure, a timeout, close()), or finished at the drain's end: closed once
// what its client had sent by then (read already, or waiting in the socket)
// is read and answered, or at the drain's give-up time with whatever is
// left. Either way the close lingers: the FIN goes out after the answers
// written, and what the client still sends is read and dropped for a while.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>

#include <boost/asio/awaitable.hpp>
#include <boost/asio/ip/tcp.hpp>

namespace fflight::server {

class session_drain {
  public:
    using clock_type = std::chrono::steady_clock;
    using tcp = boost::asio::ip::tcp;

    bool closed() const { return life_ == lifecycle::closed; }
    bool finishing() const { return life_ == lifecycle::finishing; }
    // Marks the connection closed; false when it was already.
    bool close();

    // Bytes read from the socket.
    void count_received(std::size_t n) { received_ += n; }
    // finish(): what was received and the `waiting` bytes in the socket are
    // to be read and answered before the connection closes, by `give_up`.
    void finish(std::size_t waiting, clock_type::time_point give_up);
    // finish() gives up now (a client flooding a draining server never lets
    // its reader catch up).
    bool gave_up() const { return finishing() && clock_type::now() >= give_up_; }
    // How long a writer with nothing to write waits for a wake-up.
    clock_type::time_point writer_wait() const { return finishing() ? give_up_ : clock_type::time_point::max(); }
    // Finishing is done: the reader waits on the socket (so what it had
    // buffered is handled), it has read everything sent before finish(), and
    // every answer is out.
    bool finished(bool reader_waiting, std::size_t in_flight) const {
        return finishing() && reader_waiting && received_ >= finish_at_ && in_flight == 0;
    }

    // The lingering close: shuts the sending side, cancels the pending read,
    // drops what the client still sends until it closes or `linger_for` passes,
    // then closes the socket. `owner` keeps the socket alive until then.
    static void linger_close(tcp::socket& socket, std::chrono::steady_clock::duration linger_for,
                             std::shared_ptr<void> owner);

  private:
    static boost::asio::awaitable<void> linger(tcp::socket& socket, std::chrono::steady_clock::duration linger_for,
                                               std::shared_ptr<void> owner);

    // finishing: finish() was called: close once what was sent before it is
    // answered; closed: the connection is closed (the socket lingers, then closes).
    enum class lifecycle { open, finishing, closed };
    lifecycle life_ = lifecycle::open;
    std::uint64_t received_ = 0;        // bytes read from the socket
    std::uint64_t finish_at_ = 0;       // received_ plus what waited in the socket at finish()
    clock_type::time_point give_up_{};  // finish()'s give_up
};

}  // namespace fflight::server
