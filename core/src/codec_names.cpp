// The names of error codes and ops, as the protocol spells them.
#include "fflight/error.hpp"
#include "fflight/protocol.hpp"

namespace fflight {

std::string_view to_string(error_code code) {
    switch (code) {
        case error_code::parse_error:
            return "parse_error";
        case error_code::invalid_argument:
            return "invalid_argument";
        case error_code::too_large:
            return "too_large";
        case error_code::busy:
            return "busy";
        case error_code::unavailable:
            return "unavailable";
        case error_code::internal:
            return "internal";
        case error_code::unauthorized:
            return "unauthorized";
        case error_code::deadline_exceeded:
            return "deadline_exceeded";
    }
    return "internal";
}

std::string_view to_string(op_kind op) {
    switch (op) {
        case op_kind::light:
            return "light";
        case op_kind::health:
            return "health";
        case op_kind::info:
            return "info";
        case op_kind::stats:
            return "stats";
        case op_kind::unknown:
            return "unknown";
    }
    return "light";
}

}  // namespace fflight
