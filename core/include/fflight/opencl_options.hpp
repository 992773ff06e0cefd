// What an OpenCL engine is asked to run on and how: platform, devices,
// vector width, work-group size, kernel variants; from the environment or
// set by the caller.
#pragma once

#include <string>

namespace fflight {

struct opencl_options {
    // Platform: a case-insensitive substring of its name; empty prefers PoCL.
    std::string platform;
    // Devices: "auto", "all", a comma-separated index list ("0,2"), or a
    // case-insensitive substring of the device name; ":split" or ":split=K"
    // after any of them partitions each device into sub-devices of K
    // compute units (default 1).
    std::string devices = "auto";
    unsigned vector_width = 0;  // vertices per work-item (1, 4, 8, 16); 0: twice the device's preferred width, up to 16
    unsigned work_group = 0;    // work-items per work-group; 0: default
    bool specialize = true;     // compile variants for the features batches use (else generic only)
    // Of those, at most this many with a launch's shared exponents as
    // constants (program_cache::ready); 0: none.
    unsigned exponent_variants = 16;
    // Background builds (the 8-bit generic variant, specialized ones) wait
    // for ready(): a server's start then compiles only what its first job
    // needs, without them competing for the cores.
    bool defer_builds = false;

    // FFLIGHT_OPENCL_PLATFORM, FFLIGHT_DEVICES, FFLIGHT_VECTOR_WIDTH,
    // FFLIGHT_WORK_GROUP, FFLIGHT_SPECIALIZE (0 or 1) override the defaults:
    // for benchmarks and tests; fflightd reads the same variables, and flags
    // of the same names, through its options table (server/config.cpp).
    static opencl_options from_environment();
};

// The vertices per work-item an engine takes when opencl_options leaves it
// to the devices: twice their smallest preferred float vector width, up to
// 16, rounded down to a width lighting.cl is written for (1, 4, 8, 16).
unsigned default_vector_width(unsigned preferred_float_width);

}  // namespace fflight
