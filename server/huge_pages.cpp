// fflightd's big allocations through operator new (16 MiB and more) on
// transparent huge pages, as host_buffer's are (fflight::allocate_pages).
//
// A first touch of fresh memory faults once per 4 KiB page, or once per
// 2 MiB on huge pages (docs/PERFORMANCE.md has the cost measured). Besides
// the pooled host_buffers, big jobs allocate big through operator new:
// simdjson's parser takes about twice a document for its tape and indexes
// (a 4M-vertex JSON request is 272 MB of text), fresh the first time each
// codec thread meets a document that big and for any over 1 GiB (the
// codec's reader, codec_json_read.cpp, keeps smaller ones). THP in "madvise" mode (Debian's
// default) grants huge pages on request; elsewhere the advice is ignored.
//
// Only in the daemon's executable, and not under the sanitizers, which
// bring their own allocator.
#include <cstddef>
#include <cstdlib>
#include <new>

#include "fflight/host_buffer.hpp"

#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)

namespace {

constexpr std::size_t big = std::size_t{16} << 20;

void* allocate(std::size_t bytes) noexcept {
    if (bytes < big) return std::malloc(bytes == 0 ? 1 : bytes);
    return fflight::allocate_pages(bytes, alignof(std::max_align_t));
}

void* allocate_or_throw(std::size_t bytes) {
    void* p = allocate(bytes);
    if (p == nullptr) throw std::bad_alloc();
    return p;
}

}  // namespace

// The replaceable allocation functions ([new.delete]); the aligned forms keep
// the library's (aligned_alloc and free, compatible with these).
void* operator new(std::size_t bytes) { return allocate_or_throw(bytes); }
void* operator new[](std::size_t bytes) { return allocate_or_throw(bytes); }
void* operator new(std::size_t bytes, const std::nothrow_t&) noexcept { return allocate(bytes); }
void* operator new[](std::size_t bytes, const std::nothrow_t&) noexcept { return allocate(bytes); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }

#endif
