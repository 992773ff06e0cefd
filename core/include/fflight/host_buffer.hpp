// Page-aligned host memory, recycled through a process-wide pool. Kernels
// read and write it in place (CL_MEM_USE_HOST_PTR), the network receives
// straight into it, and reuse avoids the slow first touch of fresh pages.
#pragma once

#include <cstddef>
#include <cstdint>

namespace fflight {

// `bytes` of memory aligned to `alignment` (a power of two), backed by
// transparent huge pages when 2 MiB or more where the system grants them on
// request (fresh memory is slow to touch here; see host_buffer.cpp). Freed
// with std::free; null when out of memory.
void* allocate_pages(std::size_t bytes, std::size_t alignment) noexcept;

class host_buffer {
  public:
    static constexpr std::size_t alignment = 4096;

    host_buffer() = default;
    // `bytes` usable bytes (contents unspecified; see zeroed()).
    explicit host_buffer(std::size_t bytes);
    static host_buffer zeroed(std::size_t bytes);

    host_buffer(host_buffer&& other) noexcept;
    host_buffer& operator=(host_buffer&& other) noexcept;
    host_buffer(const host_buffer&) = delete;
    host_buffer& operator=(const host_buffer&) = delete;
    ~host_buffer();

    std::byte* data() { return data_; }
    const std::byte* data() const { return data_; }
    std::size_t size() const { return size_; }
    std::size_t capacity() const { return capacity_; }
    bool empty() const { return size_ == 0; }

    template <class T>
    T* as() {
        return reinterpret_cast<T*>(data_);
    }
    template <class T>
    const T* as() const {
        return reinterpret_cast<const T*>(data_);
    }

    // Bytes cached for reuse right now, across the process.
    static std::size_t pooled_bytes();
    // Upper bound on the bytes the pool keeps for reuse (default 1 GiB;
    // fflightd sets --buffer-pool-bytes).
    static void set_pool_limit(std::size_t bytes);

  private:
    void release() noexcept;

    std::byte* data_ = nullptr;
    std::size_t size_ = 0;
    std::size_t capacity_ = 0;
};

}  // namespace fflight
