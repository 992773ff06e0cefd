// host_buffer and its pool: size classes of powers of two pages, a mutex, and
// a cap on what is kept idle so a burst of big jobs does not pin memory.
#include "fflight/host_buffer.hpp"

#include <sys/mman.h>
#include <algorithm>
#include <array>
#include <bit>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <new>
#include <utility>
#include <vector>

namespace fflight {
namespace {

constexpr std::size_t class_count = 48;

struct pool_state {
    std::mutex mutex;
    std::array<std::vector<std::byte*>, class_count> free_lists;
    std::size_t pooled = 0;
    std::size_t limit = std::size_t{1} << 30;
};

pool_state& pool() {
    static pool_state* state = new pool_state;  // never destroyed: buffers may outlive statics
    return *state;
}

std::size_t class_of(std::size_t capacity) {
    return static_cast<std::size_t>(std::countr_zero(capacity / host_buffer::alignment));
}

std::size_t capacity_for(std::size_t bytes) {
    std::size_t pages = (bytes + host_buffer::alignment - 1) / host_buffer::alignment;
    return std::bit_ceil(pages == 0 ? std::size_t{1} : pages) * host_buffer::alignment;
}

}  // namespace

// Big allocations ask for transparent huge pages (THP "madvise", Debian's
// default, grants them on request): a fresh buffer's first touch then faults
// once per 2 MiB instead of once per 4 KiB; first touches of fresh receive
// buffers, parser memory and outputs were most of a 4M-vertex JSON job's
// time (docs/PERFORMANCE.md).
void* allocate_pages(std::size_t bytes, std::size_t alignment) noexcept {
    constexpr std::size_t huge_page = std::size_t{2} << 20;
    if (bytes < huge_page) return std::aligned_alloc(alignment, (bytes + alignment - 1) / alignment * alignment);
    const std::size_t rounded = (bytes + huge_page - 1) / huge_page * huge_page;
    void* p = std::aligned_alloc(std::max(alignment, huge_page), rounded);
    if (p != nullptr) (void)::madvise(p, rounded, MADV_HUGEPAGE);  // advice only: without THP, 4 KiB pages
    return p;
}

host_buffer::host_buffer(std::size_t bytes) : size_(bytes) {
    if (bytes == 0) return;
    capacity_ = capacity_for(bytes);
    auto& p = pool();
    {
        std::lock_guard lock(p.mutex);
        auto& list = p.free_lists[class_of(capacity_)];
        if (!list.empty()) {
            data_ = list.back();
            list.pop_back();
            p.pooled -= capacity_;
            return;
        }
    }
    data_ = static_cast<std::byte*>(allocate_pages(capacity_, alignment));
    if (data_ == nullptr) throw std::bad_alloc();
}

host_buffer host_buffer::zeroed(std::size_t bytes) {
    host_buffer b(bytes);
    if (bytes != 0) std::memset(b.data_, 0, bytes);
    return b;
}

host_buffer::host_buffer(host_buffer&& other) noexcept
    : data_(std::exchange(other.data_, nullptr)),
      size_(std::exchange(other.size_, 0)),
      capacity_(std::exchange(other.capacity_, 0)) {}

host_buffer& host_buffer::operator=(host_buffer&& other) noexcept {
    if (this != &other) {
        release();
        data_ = std::exchange(other.data_, nullptr);
        size_ = std::exchange(other.size_, 0);
        capacity_ = std::exchange(other.capacity_, 0);
    }
    return *this;
}

host_buffer::~host_buffer() { release(); }

void host_buffer::release() noexcept {
    if (data_ == nullptr) return;
    auto& p = pool();
    {
        std::lock_guard lock(p.mutex);
        if (p.pooled + capacity_ <= p.limit) {
            try {
                p.free_lists[class_of(capacity_)].push_back(data_);
                p.pooled += capacity_;
                data_ = nullptr;
            } catch (...) {
                // Out of memory for the list itself: fall through and free.
            }
        }
    }
    std::free(data_);
    data_ = nullptr;
    size_ = capacity_ = 0;
}

std::size_t host_buffer::pooled_bytes() {
    auto& p = pool();
    std::lock_guard lock(p.mutex);
    return p.pooled;
}

void host_buffer::set_pool_limit(std::size_t bytes) {
    auto& p = pool();
    std::vector<std::byte*> to_free;
    {
        std::lock_guard lock(p.mutex);
        p.limit = bytes;
        for (std::size_t c = class_count; c-- > 0 && p.pooled > p.limit;) {
            auto& list = p.free_lists[c];
            while (!list.empty() && p.pooled > p.limit) {
                to_free.push_back(list.back());
                list.pop_back();
                p.pooled -= alignment << c;
            }
        }
    }
    for (auto* ptr : to_free) std::free(ptr);
}

}  // namespace fflight
