// Memory of the lattice's large arrays: 64-byte aligned allocation (huge pages for large
// arrays), the size of the last-level cache, which decides whether the sweep writes with
// streaming stores, and the memory the system has available, which large arrays are checked
// against before they are allocated.
#pragma once

#include <atomic>
#include <cstddef>
#include <new>
#include <string>
#include <sys/mman.h>

namespace lbm::detail {


// Allocator of 64-byte aligned storage (one cache line, one AVX-512 vector), so that the
// population arrays can be written with aligned streaming stores. Arrays of 4 MiB or more are
// also asked to be backed by 2 MiB pages (transparent huge pages, madvise): the sweep's 38
// population streams, and the records and moments next to them, then cross a page boundary,
// where the hardware prefetchers stop and a TLB entry is needed, 512 times less often (see
// doc/design/ for the measurement). Each such array starts a different multiple of 64 bytes into its first huge
// page, so that the arrays' streams do not share their 4 KiB offsets; the address of the
// allocation sits in the 8 bytes before the array.
template <class T>
struct LineAligned {
    using value_type = T;
    static constexpr size_t kHuge = size_t(2) << 20;
    LineAligned() = default;
    template <class U>
    LineAligned(const LineAligned<U>&) {}
    T* allocate(size_t n) {
        const size_t bytes = n * sizeof(T);
        if (bytes < 2 * kHuge) return static_cast<T*>(::operator new(bytes, std::align_val_t(64)));
        static std::atomic<unsigned> count{0};
        const size_t off = 64 * (1 + (7 * count++) % 60);
        char* raw = static_cast<char*>(::operator new(bytes + off, std::align_val_t(kHuge)));
#if defined(MADV_HUGEPAGE)
        madvise(raw, (bytes + off) / kHuge * kHuge, MADV_HUGEPAGE);  // a hint: failure is harmless
#endif
        reinterpret_cast<void**>(raw + off)[-1] = raw;
        return reinterpret_cast<T*>(raw + off);
    }
    void deallocate(T* p, size_t n) {
        if (n * sizeof(T) < 2 * kHuge) {
            ::operator delete(p, std::align_val_t(64));
        } else {
            ::operator delete(reinterpret_cast<void**>(p)[-1], std::align_val_t(kHuge));
        }
    }
    template <class U>
    bool operator==(const LineAligned<U>&) const { return true; }
    template <class U>
    bool operator!=(const LineAligned<U>&) const { return false; }
};

// Size in bytes of the largest cache that the first CPU shares with others (the last-level
// cache the lattice's threads have), read once; 32 MiB if the system does not say.
long last_level_cache_bytes();

// Bytes the system can give new allocations without swapping: MemAvailable of /proc/meminfo,
// read on every call (it changes as other programs run); -1 where it cannot be read.
double available_memory_bytes();

// Where available_memory_bytes() comes from, for messages: "MemAvailable in /proc/meminfo".
const char* available_memory_source();

// A byte count for messages: "30500000000 bytes (30.5 GB)".
std::string bytes_text(double bytes);

// v.resize(n), with room for 1/8 more where it has to grow: a table whose size moves by a few
// entries from one update to the next is reallocated (and its new pages touched) once, at
// its first growth, not each time it passes its size by one.
template <class V>
void resize_with_headroom(V& v, std::size_t n) {
    if (n > v.capacity()) v.reserve(n + n / 8);
    v.resize(n);
}

}  // namespace lbm::detail
