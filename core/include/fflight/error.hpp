// Errors of the protocol: a small fixed set of codes, each with the field it
// concerns. Inside the code they travel as exceptions (fflight::error); one
// boundary (request_handler) turns them into error responses.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace fflight {

enum class error_code {
    parse_error,       // the bytes are not a well-formed message
    invalid_argument,  // a well-formed message with a field that breaks a rule
    too_large,         // over a size limit (message bytes, vertices, lights)
    busy,              // the queue is full: retry later
    unavailable,       // the server is shutting down or not ready
    internal,          // a fault of ours
    unauthorized,      // the server wants a token and the request has none or a wrong one
};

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
