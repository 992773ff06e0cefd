// Errors of the protocol: a small fixed set of codes, each with the field it
// concerns. Inside the code they travel as exceptions (fflight::error); one
// boundary (request_handler) turns them into error responses.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

namespace fflight {

enum class error_code {
    parse_error,        // the bytes are not a well-formed message
    invalid_argument,   // a well-formed message with a field that breaks a rule
    too_large,          // over a size limit (message bytes, vertices, lights)
    busy,               // the queue is full: retry later
    unavailable,        // the server is shutting down or not ready
    internal,           // a fault of ours
    unauthorized,       // the server wants a token and the request has none or a wrong one
    deadline_exceeded,  // the job's deadline_ms passed before its compute could start (or between its slices)
};

// Every code, for those that count or read them (metrics, the client's
// decoder): a new code goes in the enum, here, and in to_string (a switch
// the compiler checks).
inline constexpr error_code all_error_codes[] = {
    error_code::parse_error, error_code::invalid_argument, error_code::too_large,    error_code::busy,
    error_code::unavailable, error_code::internal,         error_code::unauthorized, error_code::deadline_exceeded};
inline constexpr std::size_t error_code_count = sizeof all_error_codes / sizeof all_error_codes[0];
static_assert(
    [] {
        for (std::size_t i = 0; i < error_code_count; ++i) {
            if (static_cast<std::size_t>(all_error_codes[i]) != i) return false;
        }
        return true;
    }(),
    "all_error_codes lists every code in the enum's order (metrics index by it)");

std::string_view to_string(error_code code);

// An error with its code and the path of the field concerned ("" if none).
class error : public std::runtime_error {
  public:
    error(error_code code, std::string field, const std::string& message)
        : std::runtime_error(message), code_(code), field_(std::move(field)) {}

    error_code code() const { return code_; }
    const std::string& field() const { return field_; }

  private:
    error_code code_;
    std::string field_;
};

// Shorthand for the most common error: `field: message`.
[[noreturn]] inline void fail(std::string field, const std::string& message) {
    throw error(error_code::invalid_argument, std::move(field), message);
}

}  // namespace fflight
