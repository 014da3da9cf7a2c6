// The allocator of long run buffers (large_block.hpp): large blocks are
// 2 MiB aligned, advised for huge pages, whole and writable; small ones come
// from operator new; a vector growing across the threshold keeps its values.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "switchtune/core/large_block.hpp"
#include "switchtune/core/trace.hpp"

namespace {

using switchtune::kLargeBlockBytes;
using switchtune::LargeBlockAllocator;

// The VmFlags of the mapping of /proc/self/smaps that holds `p` ("" if none).
std::string vm_flags_of(const void* p) {
  std::ifstream in("/proc/self/smaps");
  const auto a = reinterpret_cast<std::uintptr_t>(p);
  std::string line;
  bool inside = false;
  while (std::getline(in, line)) {
    std::uintptr_t lo = 0, hi = 0;
    char dash = 0;
    std::istringstream head(line);
    if (head >> std::hex >> lo >> dash >> hi && dash == '-' && line.find(':') > line.find(' ')) {
      inside = lo <= a && a < hi;
      continue;
    }
    if (inside && line.rfind("VmFlags:", 0) == 0) return line;
  }
  return "";
}

TEST(LargeBlockTest, LargeBlocksAreAlignedAdvisedAndWholeSmallOnesAreOrdinary) {
  std::mt19937_64 g(7);
  for (std::size_t bytes : {std::size_t{1}, std::size_t{4096}, kLargeBlockBytes - 1, kLargeBlockBytes,
                            kLargeBlockBytes + 1, 5 * kLargeBlockBytes / 2, 3 * kLargeBlockBytes, std::size_t{10} << 20}) {
    void* p = switchtune::large_block_allocate(bytes);
    ASSERT_NE(p, nullptr);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % alignof(std::max_align_t), 0u) << bytes;
    if (bytes >= kLargeBlockBytes) {
      EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % (std::size_t{2} << 20), 0u) << bytes << " bytes: 2 MiB aligned";
      const std::string flags = vm_flags_of(p);
      EXPECT_NE(flags.find(" hg"), std::string::npos) << bytes << " bytes: advised for huge pages (" << flags << ")";
    }
    // Every byte is ours: fill with a pattern, read it back.
    std::vector<unsigned char> pattern(bytes);
    for (auto& c : pattern) c = static_cast<unsigned char>(g());
    std::memcpy(p, pattern.data(), bytes);
    EXPECT_EQ(std::memcmp(p, pattern.data(), bytes), 0) << bytes;
    switchtune::large_block_deallocate(p, bytes);
  }
  switchtune::large_block_deallocate(nullptr, kLargeBlockBytes);  // no-op
}

// A freed large block serves the next block of its size (no new mapping),
// not one of another size; a reused block is still whole and advised.
TEST(LargeBlockTest, AFreedBlockServesTheNextOfItsSizeOnly) {
  switchtune::large_block_release_spares();  // whatever other tests of this process left
  const std::size_t bytes = (std::size_t{27} << 20) / 2;  // 13.5 MiB: 14 MiB mapped
  void* a = switchtune::large_block_allocate(bytes);
  std::memset(a, 0x5a, bytes);
  switchtune::large_block_deallocate(a, bytes);
  void* b = switchtune::large_block_allocate(bytes - 4096);  // the same 14 MiB
  EXPECT_EQ(b, a) << "the spare block is reused";
  void* c = switchtune::large_block_allocate(bytes + (std::size_t{2} << 20));  // 16 MiB
  EXPECT_NE(c, a);
  std::memset(c, 0x11, bytes);
  EXPECT_NE(vm_flags_of(b).find(" hg"), std::string::npos);
  std::memset(b, 0x22, bytes - 4096);
  EXPECT_EQ(static_cast<unsigned char*>(b)[bytes - 4097], 0x22);
  // Only whole 2 MiB pages are advised: the tail of a 13.5 MiB block is not.
  EXPECT_EQ(vm_flags_of(static_cast<char*>(b) + bytes - 4097).find(" hg"), std::string::npos) << "the tail stays in small pages";
  switchtune::large_block_deallocate(c, bytes + (std::size_t{2} << 20));
  switchtune::large_block_deallocate(b, bytes - 4096);
  // A block of another size unmaps the spares first: b (now spare) is gone
  // or lies inside the new block.
  const std::size_t other = bytes + (std::size_t{4} << 20);
  char* d = static_cast<char*>(switchtune::large_block_allocate(other));
  const char* bb = static_cast<const char*>(b);
  EXPECT_TRUE(vm_flags_of(b).empty() || (bb >= d && bb < d + other)) << "the spare block was unmapped";
  switchtune::large_block_deallocate(d, other);
  switchtune::large_block_release_spares();
  EXPECT_TRUE(vm_flags_of(d).empty()) << "released";
}

// Over-aligned types (Eigen's fixed-capacity vectors under AVX or AVX-512)
// get their alignment from small and large blocks alike.
TEST(LargeBlockTest, OverAlignedTypesGetTheirAlignment) {
  struct alignas(64) Wide {
    double x[8];
  };
  std::vector<Wide, LargeBlockAllocator<Wide>> v;
  for (std::size_t n : {std::size_t{1}, std::size_t{3}, kLargeBlockBytes / sizeof(Wide) + 1}) {
    v.assign(n, Wide{{1, 2, 3, 4, 5, 6, 7, 8}});
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(v.data()) % 64, 0u) << n;
    EXPECT_EQ(v.back().x[7], 8.0);
    v.clear();
    v.shrink_to_fit();
  }
  for (std::size_t align : {std::size_t{32}, std::size_t{64}, std::size_t{256}}) {
    void* p = switchtune::large_block_allocate(100, align);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % align, 0u) << align;
    switchtune::large_block_deallocate(p, 100, align);
  }
}

TEST(LargeBlockTest, AVectorGrowingAcrossTheThresholdKeepsItsValues) {
  std::vector<double, LargeBlockAllocator<double>> v;
  std::vector<double> plain;
  std::mt19937_64 g(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (std::size_t k = 0; k < 3 * kLargeBlockBytes / sizeof(double); ++k) {
    const double x = u(g);
    v.push_back(x), plain.push_back(x);
  }
  ASSERT_EQ(v.size(), plain.size());
  EXPECT_TRUE(std::equal(v.begin(), v.end(), plain.begin()));
  v.resize(100), plain.resize(100);
  v.shrink_to_fit();  // back to a small block
  EXPECT_TRUE(std::equal(v.begin(), v.end(), plain.begin()));
  // A trace's samples use it and copy as any vector.
  switchtune::Trace tr;
  tr.n = 2;
  tr.samples.resize(kLargeBlockBytes / sizeof(switchtune::Sample) + 10);
  tr.samples.back().t = 4.25;
  const switchtune::Trace copy = tr;
  EXPECT_EQ(copy.samples.back().t, 4.25);
  EXPECT_NE(vm_flags_of(tr.samples.data()).find(" hg"), std::string::npos);
}

}  // namespace
