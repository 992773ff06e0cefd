#include "fflight/reference_backend.hpp"

#include "fflight/reference.hpp"

namespace fflight {

reference_backend::reference_backend(std::size_t threads) {
    for (std::size_t i = 0; i < (threads == 0 ? 1 : threads); ++i) {
        devices_.push_back({"reference", "reference", 1, 1});
    }
}

void reference_backend::run(std::size_t, std::span<job* const> jobs, std::span<lit_colors* const> outputs) {
    for (std::size_t i = 0; i < jobs.size(); ++i) reference_light(*jobs[i], *outputs[i]);
}

}  // namespace fflight
