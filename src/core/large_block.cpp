#include "switchtune/core/large_block.hpp"

#include <sys/mman.h>

#include <array>
#include <cstdint>
#include <mutex>

namespace switchtune {

namespace {
constexpr std::size_t kHuge = std::size_t{2} << 20;
std::size_t rounded(std::size_t bytes) { return (bytes + kHuge - 1) / kHuge * kHuge; }

// Freed large blocks kept for a next block of the same size (a verifier or a
// study records one trace after another, all of one length): reusing one
// costs no page faults and no zeroing, as glibc's heap would reuse memory.
// At most kSpareBlocks blocks and kSpareBytes bytes are kept.
constexpr std::size_t kSpareBlocks = 4;
constexpr std::size_t kSpareBytes = std::size_t{64} << 20;
struct Spare {
  void* p = nullptr;
  std::size_t size = 0;
};
std::mutex g_spare_mu;
std::array<Spare, kSpareBlocks> g_spare;
std::size_t g_spare_bytes = 0;

void release_spares_locked() {
  for (Spare& s : g_spare)
    if (s.p != nullptr) ::munmap(s.p, s.size), s = Spare{};
  g_spare_bytes = 0;
}

// A spare block of `size` bytes, or nullptr; on a miss every spare block is
// unmapped first, so that spares never add to the peak memory of a process
// whose blocks change size (a heap would reuse them for any size).
void* take_spare(std::size_t size) {
  std::lock_guard<std::mutex> lock(g_spare_mu);
  for (Spare& s : g_spare)
    if (s.p != nullptr && s.size == size) {
      void* p = s.p;
      s = Spare{};
      g_spare_bytes -= size;
      return p;
    }
  release_spares_locked();
  return nullptr;
}

bool keep_spare(void* p, std::size_t size) {
  std::lock_guard<std::mutex> lock(g_spare_mu);
  if (g_spare_bytes + size > kSpareBytes) return false;
  for (Spare& s : g_spare)
    if (s.p == nullptr) {
      s = Spare{p, size};
      g_spare_bytes += size;
      return true;
    }
  return false;
}
}  // namespace

void large_block_release_spares() noexcept {
  std::lock_guard<std::mutex> lock(g_spare_mu);
  release_spares_locked();
}

void* large_block_allocate(std::size_t bytes, std::size_t align) {
  if (bytes < kLargeBlockBytes)
    return align > __STDCPP_DEFAULT_NEW_ALIGNMENT__ ? ::operator new(bytes, std::align_val_t{align}) : ::operator new(bytes);
  const std::size_t size = rounded(bytes);
  if (size < bytes || size + kHuge < size) throw std::bad_alloc();
  if (void* p = take_spare(size)) return p;
  // Map one huge page more than needed, keep the 2 MiB-aligned part, unmap the rest.
  void* m = ::mmap(nullptr, size + kHuge, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (m == MAP_FAILED) throw std::bad_alloc();
  const std::uintptr_t raw = reinterpret_cast<std::uintptr_t>(m);
  const std::uintptr_t aligned = (raw + kHuge - 1) & ~(static_cast<std::uintptr_t>(kHuge) - 1);
  if (aligned > raw) ::munmap(m, aligned - raw);
  if (const std::uintptr_t tail = raw + size + kHuge - (aligned + size); tail > 0)
    ::munmap(reinterpret_cast<void*>(aligned + size), tail);
  void* p = reinterpret_cast<void*>(aligned);
  // Huge pages for the whole 2 MiB pages of the block only: the tail stays in
  // small pages, so the memory in use is what is touched, not a rounded size.
  // A hint: without it the block is plain pages.
  ::madvise(p, bytes / kHuge * kHuge, MADV_HUGEPAGE);
  return p;
}

void large_block_deallocate(void* p, std::size_t bytes, std::size_t align) noexcept {
  if (p == nullptr) return;
  if (bytes < kLargeBlockBytes) {
    if (align > __STDCPP_DEFAULT_NEW_ALIGNMENT__)
      ::operator delete(p, std::align_val_t{align});
    else
      ::operator delete(p);
    return;
  }
  const std::size_t size = rounded(bytes);
  if (!keep_spare(p, size)) ::munmap(p, size);
}

}  // namespace switchtune
