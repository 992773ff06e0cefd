// What a server would refuse, asked before a job is built: its `info`
// limits (docs/PROTOCOL.md, "Limits and timeouts"), and the checks that turn
// a job too large for them into a message with the server's numbers.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "connection.hpp"

namespace fflight::client {

// One limit of one server: its value and the `info` member it came from.
struct server_limit {
    std::uint64_t value = 0;
    std::string server;  // HOST:PORT
};

// The smallest of each limit over the servers that reported them; a limit no server reported is
// empty (not checked).
struct server_limits {
    std::optional<server_limit> max_vertices, max_lights, max_message_bytes, max_objects;

    // Keeps, for each limit, the smaller of this one's and `info`'s (from `server`).
    void merge(const server_info& info, const std::string& server);

    // Throws std::runtime_error "<what> is over HOST:PORT's limit of N vertices per job (info:
    // max_vertices)" when `vertices` are more than the smallest limit; the same for lights and the
    // bytes of one request message.
    void check_vertices(std::uint64_t vertices, const std::string& what) const;
    void check_lights(std::uint64_t lights, const std::string& what) const;
    void check_message_bytes(std::uint64_t bytes, const std::string& what) const;
    // The objects of one scene job (info: max_objects).
    void check_objects(std::uint64_t objects, const std::string& what) const;
};

// Asks `c`'s server for its limits. A server that answers `info` with an error (it requires a
// token the client does not have, or is older than `info`) returns nothing and `note` says why;
// an answer that is not fflight's throws (connection::receive).
std::optional<server_info> ask_info(connection& c, const std::string& token, std::chrono::milliseconds timeout,
                                    std::string& note);

// The limits of `servers` (each asked on a connection of its own; the same address once), for
// bench: a server that cannot be reached, does not speak fflight's protocol or does not answer
// `info` is left out with a note on stderr ("fflight COMMAND: ..."), its failures being the
// load's to count.
server_limits ask_limits(const std::vector<server_address>& servers, const std::string& token,
                         std::chrono::milliseconds timeout, const std::string& command);

// The least bytes a request for `vertices` vertices takes, before it is built: a binary one's
// positions and normals (24 bytes a vertex); a JSON one's six numbers of at least "0," each.
inline std::uint64_t request_floor_bytes(std::uint64_t vertices, bool binary) { return vertices * (binary ? 24 : 12); }

}  // namespace fflight::client
