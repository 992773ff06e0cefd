#include "fflight/reference_backend.hpp"

#include "fflight/reference.hpp"

namespace fflight {

reference_backend::reference_backend(std::size_t threads) {
    for (std::size_t i = 0; i < (threads == 0 ? 1 : threads); ++i) {
        devices_.push_back({"reference", "reference", 1, 1});
    }
}

void reference_backend::run(std::size_t, std::span<const work_item> items) {
    for (const work_item& w : items) reference_light_range(*w.j, *w.out, w.first, w.count);
}

}  // namespace fflight
