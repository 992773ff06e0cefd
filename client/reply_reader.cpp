// reply_reader: answers read through a fixed buffer, their colors skipped.
#include "reply_reader.hpp"

#include <algorithm>
#include <cstring>
#include <span>
#include <string_view>

#include "fflight/binary_frame.hpp"
#include "fflight/error.hpp"
#include "fflight/job_codec.hpp"

namespace fflight::client {

namespace asio = boost::asio;
namespace {
constexpr auto use_tuple = asio::as_tuple(asio::use_awaitable);
constexpr std::size_t head_bytes = 64;
}  // namespace

reply_reader::reply_reader(std::shared_ptr<socket_type> socket)
    : socket_(std::move(socket)), buf_(new char[buffer_bytes]) {}

asio::awaitable<bool> reply_reader::fill(std::size_t want) {
    while (end_ - begin_ < want) {
        if (buffer_bytes - begin_ < want) {
            std::memmove(buf_.get(), buf_.get() + begin_, end_ - begin_);
            end_ -= begin_;
            begin_ = 0;
        }
        auto [ec, n] = co_await socket_->read_some(asio::buffer(buf_.get() + end_, buffer_bytes - end_));
        if (ec) co_return false;
        end_ += n;
    }
    co_return true;
}

asio::awaitable<bool> reply_reader::skip(std::uint64_t bytes) {
    while (bytes > 0) {
        const std::size_t here = static_cast<std::size_t>(std::min<std::uint64_t>(bytes, end_ - begin_));
        begin_ += here;
        bytes -= here;
        if (bytes == 0) break;
        begin_ = end_ = 0;
        if (!co_await fill(1)) co_return false;
    }
    co_return true;
}

asio::awaitable<bool> reply_reader::next(reply& out) {
    out = reply{};
    if (!co_await fill(1)) co_return false;
    bool ok;  // (not `co_return co_await`: GCC 12 miscompiles it here)
    if (buf_[begin_] == 'F')
        ok = co_await next_frame(out);  // a binary frame
    else
        ok = co_await next_line(out);
    co_return ok;
}

// A binary frame: its envelope decoded, its sections skipped.
asio::awaitable<bool> reply_reader::next_frame(reply& out) {
    if (!co_await fill(binary::header_bytes)) co_return false;
    const char* const at = buf_.get() + begin_;
    const binary::header h = binary::parse_header(std::span<const unsigned char, binary::header_bytes>(
        reinterpret_cast<const unsigned char*>(at), binary::header_bytes));
    const std::size_t table = h.section_count * binary::section_entry_bytes;
    if (!co_await fill(binary::header_bytes + table + h.envelope_bytes)) co_return false;
    const char* const frame = buf_.get() + begin_;  // fill may have moved it
    const auto sections = binary::parse_sections(
        std::span<const unsigned char>(reinterpret_cast<const unsigned char*>(frame + binary::header_bytes), table),
        h.section_count);
    std::uint64_t payload = 0;
    for (const auto& sec : sections) payload += sec.bytes;
    const std::string_view envelope(frame + binary::header_bytes + table, h.envelope_bytes);
    out.head.assign(envelope.substr(0, head_bytes));
    try {
        out.r = decode_binary_response(envelope, lit_colors{});
        out.readable = true;
    } catch (const error&) {
    }
    out.bytes = binary::header_bytes + table + h.envelope_bytes + payload;
    begin_ += binary::header_bytes + table + h.envelope_bytes;
    const bool ok = co_await skip(payload);
    co_return ok;
}

// A JSON line, fed to the skimmer piece by piece up to its '\n'.
asio::awaitable<bool> reply_reader::next_line(reply& out) {
    for (;;) {
        const char* at = buf_.get() + begin_;
        const char* nl = static_cast<const char*>(std::memchr(at, '\n', end_ - begin_));
        const std::size_t take = nl ? static_cast<std::size_t>(nl - at) : end_ - begin_;
        skimmer_.feed({at, take});
        if (out.head.size() < head_bytes) out.head.append(at, std::min(take, head_bytes - out.head.size()));
        out.bytes += take;
        begin_ += take;
        if (nl) break;
        begin_ = end_ = 0;
        if (!co_await fill(1)) co_return false;  // the reader goes with its connection
    }
    ++begin_;
    ++out.bytes;
    try {
        out.r = skimmer_.finish();
        out.readable = true;
    } catch (const error&) {
    }
    co_return true;
}

}  // namespace fflight::client
