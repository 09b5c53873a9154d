#include "core/mesh/big_vector.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <numeric>

namespace facet {
namespace {

TEST(BigVector, KeepsItsValuesThroughGrowthCopiesAndShrinking) {
  BigVector<std::uint32_t> v;
  // From small (operator new) through the 2 MiB boundary (mapped pages) and on, by push_back.
  for (std::uint32_t i = 0; i < 3'000'000; ++i) v.push_back(i * 7u);
  for (std::uint32_t i = 0; i < v.size(); i += 997) ASSERT_EQ(v[i], i * 7u);
  EXPECT_EQ(v.back(), 2'999'999u * 7u);
  BigVector<std::uint32_t> copy = v;
  v.assign(10, 1);
  v.shrink_to_fit();
  EXPECT_EQ(std::accumulate(v.begin(), v.end(), 0u), 10u);
  EXPECT_EQ(copy.size(), 3'000'000u);
  EXPECT_EQ(copy[2'999'999], 2'999'999u * 7u);
  copy.resize(1'000'000);
  copy.shrink_to_fit();
  EXPECT_EQ(copy[999'999], 999'999u * 7u);
}

TEST(BigVector, LargeArraysStartOnAHugePageBoundary) {
  BigVector<double> big(HugePageAllocator<double>::kPage / sizeof(double) + 1, 1.5);
  BigVector<double> small(100, 2.5);
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % HugePageAllocator<double>::kPage, 0u);
#endif
  EXPECT_EQ(big.back(), 1.5);
  EXPECT_EQ(small.front(), 2.5);
}

}  // namespace
}  // namespace facet
