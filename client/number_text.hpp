// Numbers in the client's messages and options: written short (as many
// digits as the text needs, up to six) and read whole (a finite number and
// nothing after it).
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace fflight::client {

inline std::string short_number(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

// A finite number, all of `text`.
inline bool read_number(const std::string& text, double& v) {
    char* end = nullptr;
    v = std::strtod(text.c_str(), &end);
    return !text.empty() && *end == '\0' && std::isfinite(v);
}

}  // namespace fflight::client
