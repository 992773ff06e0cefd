// The CPU reference as a backend: `threads` workers, each a "device".
#pragma once

#include <vector>

#include "fflight/compute_backend.hpp"

namespace fflight {

class reference_backend final : public compute_backend {
  public:
    explicit reference_backend(std::size_t threads);

    std::size_t device_count() const override { return devices_.size(); }
    const device_description& device(std::size_t index) const override { return devices_.at(index); }
    unsigned batch_key(const job&) const override { return 0; }
    using compute_backend::run;
    void run(std::size_t device, std::span<const work_item> items) override;

  private:
    std::vector<device_description> devices_;
};

}  // namespace fflight
