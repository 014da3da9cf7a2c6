#pragma once
/// @file large_block.hpp
/// An allocator for the long buffers of a run (a trace of a paper cycle is
/// about 5 MB): blocks of at least kLargeBlockBytes are mapped on 2 MiB
/// boundaries and advised for transparent huge pages, so that filling one
/// costs a few page faults instead of one per 4 KiB (measured: a one-cycle
/// `simulate` went from about 1 700 to about 500 page faults); smaller blocks
/// come from operator new. Only a hint: where the kernel gives no huge pages
/// the block works as any other. Only the block's whole 2 MiB pages are
/// advised (the tail is small pages: what is in use is what is touched). A
/// few freed blocks (at most 4, 64 MB) are kept for the next block of the same
/// size, as a heap would reuse memory; a block of another size unmaps them first.

#include <cstddef>
#include <new>

namespace switchtune {

/// Blocks of this size or more are mapped apart (2 MiB: one huge page).
inline constexpr std::size_t kLargeBlockBytes = std::size_t{2} << 20;

/// `bytes` bytes aligned to `align` (a power of two; large blocks are 2 MiB
/// aligned); @throws std::bad_alloc.
void* large_block_allocate(std::size_t bytes, std::size_t align = __STDCPP_DEFAULT_NEW_ALIGNMENT__);
/// Frees a block from large_block_allocate of the same `bytes` and `align`.
void large_block_deallocate(void* p, std::size_t bytes, std::size_t align = __STDCPP_DEFAULT_NEW_ALIGNMENT__) noexcept;
/// Unmaps the freed blocks kept for reuse (a process that is done with runs
/// can give their memory back).
void large_block_release_spares() noexcept;

template <class T>
struct LargeBlockAllocator {
  using value_type = T;
  LargeBlockAllocator() noexcept = default;
  template <class U>
  LargeBlockAllocator(const LargeBlockAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) {
    if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_array_new_length();
    // Eigen's fixed-capacity vectors are over-aligned with AVX (32) or AVX-512 (64).
    static_assert(alignof(T) <= kLargeBlockBytes);
    return static_cast<T*>(large_block_allocate(n * sizeof(T), alignof(T)));
  }
  void deallocate(T* p, std::size_t n) noexcept { large_block_deallocate(p, n * sizeof(T), alignof(T)); }
  template <class U>
  bool operator==(const LargeBlockAllocator<U>&) const noexcept {
    return true;
  }
};

}  // namespace switchtune
