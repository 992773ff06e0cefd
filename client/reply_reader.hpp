// The load generator's reading of one connection's answers through one
// fixed buffer, keeping only what the report needs: a binary frame's
// envelope, a JSON line without its colors (response_skimmer). The colors
// stream through unstored: the bench shares the machine with the server,
// and must not spend it copying 16 MB answers.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include <boost/asio.hpp>

#include "bench_stream.hpp"
#include "fflight/protocol.hpp"
#include "fflight/response_skimmer.hpp"

namespace fflight::client {

class reply_reader {
  public:
    using socket_type = bench_stream;

    explicit reply_reader(std::shared_ptr<socket_type> socket);

    struct reply {
        response r;             // colors empty
        bool readable = false;  // false: the codec refused the answer (r is empty)
        std::size_t bytes = 0;  // on the wire
        std::string head;       // the answer's first bytes, to show one that is not fflight's
    };

    // The next answer; false when the connection failed or ended.
    boost::asio::awaitable<bool> next(reply& out);

  private:
    static constexpr std::size_t buffer_bytes = 1 << 20;

    // Makes `want` bytes (at most buffer_bytes) available at buf_ + begin_.
    boost::asio::awaitable<bool> fill(std::size_t want);
    // Drops `bytes` of the stream.
    boost::asio::awaitable<bool> skip(std::uint64_t bytes);
    boost::asio::awaitable<bool> next_frame(reply& out);
    boost::asio::awaitable<bool> next_line(reply& out);

    std::shared_ptr<socket_type> socket_;
    std::unique_ptr<char[]> buf_;
    std::size_t begin_ = 0, end_ = 0;
    response_skimmer skimmer_;
};

}  // namespace fflight::client
