// The load generator's request, encoded once: each job sends a copy with its
// id's digits patched in (ids "b" and 12 digits, as JSON strings).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fflight/scene.hpp"

namespace fflight::client {

struct request_template {
    static constexpr std::size_t id_digits = 12;

    std::string head;                                  // JSON line, or binary head (header, table, envelope)
    std::vector<std::span<const std::byte>> sections;  // binary only
    std::size_t id_at = 0;                             // offset of the id digits in head
    std::size_t bytes = 0;

    static request_template make(const job& j, bool binary, std::string_view token);

    // `out` = the request with id number `id`.
    void stamp(std::string& out, std::uint64_t id) const;

    // The number of an id stamped by a template, from the id's JSON text as
    // an answer echoes it; UINT64_MAX for any other id.
    static std::uint64_t id_number(std::string_view id_text);
};

}  // namespace fflight::client
