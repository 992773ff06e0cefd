// One line per event on standard error: UTC time, level, message.
#pragma once

#include <string>
#include <string_view>

namespace fflight::server {

enum class log_level { debug, info, warn, error };

void set_log_level(log_level minimum);
bool log_enabled(log_level level);
void log(log_level level, std::string_view message);

// Text a client chose (an error message quoting a field name), with control
// characters as \xNN: one event stays one line, and no request forges one.
std::string escape_control(std::string_view text);

inline void log_info(std::string_view m) { log(log_level::info, m); }
inline void log_warn(std::string_view m) { log(log_level::warn, m); }
inline void log_error(std::string_view m) { log(log_level::error, m); }
inline void log_debug(std::string_view m) { log(log_level::debug, m); }

}  // namespace fflight::server
