// Builds the compute backend fflightd was asked for, and proves it before
// the server says it is ready: a warm-up job on every device, checked
// against the CPU reference.
#pragma once

#include <memory>

#include "config.hpp"
#include "fflight/compute_backend.hpp"

namespace fflight::server {

// Throws std::runtime_error with a message for the operator when the device
// cannot be used (never silently switching to another path).
std::unique_ptr<compute_backend> make_backend(const config& c);

// Lights a small job that uses every feature on each device and compares it
// with the reference; throws when they disagree.
void warm_up(compute_backend& backend);

}  // namespace fflight::server
