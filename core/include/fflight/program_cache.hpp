// The program cache: lighting.cl built once per variant (feature set and
// output format) for all of an engine's devices, on demand or in the
// background, and kept for the engine's life.
#pragma once

#include <atomic>
#include <compare>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "fflight/opencl.hpp"

namespace fflight {

// One variant of the program: the -D options it is built with.
struct program_key {
    unsigned features;  // FFL_FEATURE_* compiled in
    bool unorm8;        // 8-bit outputs (else float32)
    // Exponents every record of a launch shares, compiled in as constants
    // (FFL_SPOT_EXPONENT, FFL_SHININESS_FRONT, FFL_SHININESS_BACK): the
    // powers' squaring loops unrolled and their branches folded. -1: read
    // per light and per job, as the generic variant does.
    int spot_exponent = -1, shininess_front = -1, shininess_back = -1;
    bool has_exponents() const { return spot_exponent >= 0 || shininess_front >= 0 || shininess_back >= 0; }
    auto operator<=>(const program_key&) const = default;
};

class program_cache {
  public:
    // `builds_open` false: background builds wait for open_background_builds().
    program_cache(cl_context context, std::vector<cl_device_id> devices, unsigned width, bool builds_open,
                  std::size_t max_exponent_variants = 16);
    // Waits for the builds still running: they use the context.
    ~program_cache();
    program_cache(const program_cache&) = delete;
    program_cache& operator=(const program_cache&) = delete;

    // The program for `key`, building it now if needed (blocking); throws
    // cl::build_error when it does not compile.
    cl_program get(program_key key);
    // Whether `key`'s program is built; if it is not even started (and
    // background builds are open), starts building it in the background.
    // Variants with exponents are bounded (max_exponent_variants): past the
    // bound a new one is never started, and its launches use the variant
    // without exponents, so a stream of distinct exponents cannot keep the
    // compiler busy.
    bool ready(program_key key);
    // Opens the background builds; false if they were open already.
    bool open_background_builds() { return !builds_open_.exchange(true); }
    // Variants built or being built, and of them those with exponents.
    std::size_t size() const;
    std::size_t exponent_variants() const;
    // Waits for the variants being built in the background.
    void wait() const;

  private:
    using program_ptr = std::shared_ptr<cl::handle<cl_program>>;
    cl::handle<cl_program> build(program_key key) const;

    cl_context context_;
    std::vector<cl_device_id> devices_;
    unsigned width_;
    std::atomic<bool> builds_open_;
    mutable std::mutex mutex_;
    std::map<program_key, std::shared_future<program_ptr>> programs_;
    std::size_t max_exponent_variants_;
    std::size_t exponent_variants_ = 0;  // of programs_, those with has_exponents()
};

}  // namespace fflight
