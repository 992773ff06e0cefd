// fflightd's big allocations (16 MiB and more) on transparent huge pages.
//
// On this machine kind a first touch of fresh memory costs about 37 µs per
// 4 KiB page (256 MiB: about 1 s), against 24 ms for the same in 2 MiB
// pages. Big jobs allocate big: a 4M-vertex JSON request is 272 MB of text,
// and simdjson's parser takes about twice that for its tape and indexes,
// fresh for every such document (a parser that big is not kept between
// messages, see job_codec.cpp). host_buffer (the pooled buffers) asks for
// huge pages itself; this covers every other allocation through operator
// new, simdjson's included. THP in "madvise" mode (Debian's default) grants
// them on request; elsewhere the advice is ignored and nothing changes.
//
// Only in the daemon's executable, and not under the sanitizers, which
// bring their own allocator.
#include <cstdlib>
#include <new>

#include <sys/mman.h>

#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)

namespace {

constexpr std::size_t huge_page = std::size_t{2} << 20;
constexpr std::size_t big = std::size_t{16} << 20;

void* allocate(std::size_t bytes) noexcept {
    if (bytes < big) return std::malloc(bytes == 0 ? 1 : bytes);
    const std::size_t rounded = (bytes + huge_page - 1) / huge_page * huge_page;
    void* p = std::aligned_alloc(huge_page, rounded);
    if (p != nullptr) (void)::madvise(p, rounded, MADV_HUGEPAGE);  // advice only
    return p;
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
