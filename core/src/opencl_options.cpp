// opencl_options from the environment, and the default vector width's rule.
#include "fflight/opencl_options.hpp"

#include <algorithm>
#include <cstdlib>
#include <stdexcept>

namespace fflight {

namespace {

std::string env_or(const char* name, std::string fallback) {
    const char* v = std::getenv(name);
    return v && *v ? std::string(v) : fallback;
}

unsigned env_unsigned(const char* name, unsigned fallback) {
    const char* v = std::getenv(name);
    if (!v || !*v) return fallback;
    char* end = nullptr;
    const unsigned long value = std::strtoul(v, &end, 10);
    if (*end != '\0') throw std::runtime_error(std::string(name) + ": '" + v + "' is not a whole number");
    return static_cast<unsigned>(value);
}

}  // namespace

opencl_options opencl_options::from_environment() {
    opencl_options o;
    o.platform = env_or("FFLIGHT_OPENCL_PLATFORM", "");
    o.devices = env_or("FFLIGHT_DEVICES", "auto");
    o.vector_width = env_unsigned("FFLIGHT_VECTOR_WIDTH", 0);
    o.work_group = env_unsigned("FFLIGHT_WORK_GROUP", 0);
    o.specialize = env_unsigned("FFLIGHT_SPECIALIZE", 1) != 0;
    return o;
}

// Twice the preferred width, up to 16: the kernel is bound by the latency of
// its dependent chains (a light's terms follow one another), and two
// registers per value give the core two independent chains
// (docs/PERFORMANCE.md has the measurements); where the preference is 16
// already (AVX-512), it stays.
unsigned default_vector_width(unsigned preferred_float_width) {
    const unsigned w = 2 * std::min(preferred_float_width, 8u);
    return w >= 16 ? 16 : w >= 8 ? 8 : w >= 4 ? 4 : 1;  // only the widths lighting.cl is written for
}

}  // namespace fflight
