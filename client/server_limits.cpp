#include "server_limits.hpp"

#include <algorithm>
#include <iostream>
#include <stdexcept>

#include "fflight/job_codec.hpp"

namespace fflight::client {

namespace {

void keep_smaller(std::optional<server_limit>& limit, const server_info& info, const char* name,
                  const std::string& server) {
    for (const auto& [key, value] : info.limits) {
        if (key != name) continue;
        if (!limit || value < limit->value) limit = server_limit{value, server};
    }
}

void check(const std::optional<server_limit>& limit, std::uint64_t n, const std::string& what, const char* unit,
           const char* name) {
    if (!limit || n <= limit->value) return;
    throw std::runtime_error(what + " is over " + limit->server + "'s limit of " + std::to_string(limit->value) + " " +
                             unit + " (info: " + name + ")");
}

}  // namespace

void server_limits::merge(const server_info& info, const std::string& server) {
    keep_smaller(max_vertices, info, "max_vertices", server);
    keep_smaller(max_lights, info, "max_lights", server);
    keep_smaller(max_message_bytes, info, "max_message_bytes", server);
    keep_smaller(max_objects, info, "max_objects", server);
}

void server_limits::check_vertices(std::uint64_t vertices, const std::string& what) const {
    check(max_vertices, vertices, what, "vertices per job", "max_vertices");
}

void server_limits::check_lights(std::uint64_t lights, const std::string& what) const {
    check(max_lights, lights, what, "lights per job", "max_lights");
}

void server_limits::check_message_bytes(std::uint64_t bytes, const std::string& what) const {
    check(max_message_bytes, bytes, what, "bytes per message", "max_message_bytes");
}

void server_limits::check_objects(std::uint64_t objects, const std::string& what) const {
    check(max_objects, objects, what, "objects per scene job", "max_objects");
}

std::optional<server_info> ask_info(connection& c, const std::string& token, std::chrono::milliseconds timeout,
                                    std::string& note) {
    c.send(encode_simple_request("\"info\"", op_kind::info, token), timeout);
    const response r = c.receive(timeout);
    if (!r.ok) {
        note = "it answered info with " + std::string(to_string(r.code)) + ": " +
               (r.field.empty() ? "" : r.field + ": ") + r.message;
        return std::nullopt;
    }
    if (const auto* info = std::get_if<server_info>(&r.body)) return *info;
    note = "its answer to info has no limits";
    return std::nullopt;
}

server_limits ask_limits(const std::vector<server_address>& servers, const std::string& token,
                         std::chrono::milliseconds timeout, const std::string& command) {
    server_limits limits;
    std::vector<std::string> asked;
    for (const server_address& a : servers) {
        const std::string name = a.to_string();
        if (std::find(asked.begin(), asked.end(), name) != asked.end()) continue;
        asked.push_back(name);
        std::string note;
        try {
            connection c = connection::open(a, std::min<std::chrono::milliseconds>(timeout, std::chrono::seconds(10)));
            if (const auto info = ask_info(c, token, timeout, note)) limits.merge(*info, name);
        } catch (const std::exception& e) {
            note = e.what();
        }
        if (!note.empty())
            std::cerr << "fflight " << command << ": limits of " << name << " not checked: " << note << "\n";
    }
    return limits;
}

}  // namespace fflight::client
