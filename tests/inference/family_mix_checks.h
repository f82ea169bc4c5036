#pragma once
// The held-out family checks the airplane and ship layout tests share: both hold out 12 of a
// 4 x 3 x 4 grid of families by a Latin square (the third kind's index is the sum of the other
// two's, modulo 4), so that every kind is held out in some families and trained on in others.
#include <gtest/gtest.h>

#include <vector>

namespace echosight::seg::layout_checks {

// held_out(a, b, c) over a in [0, 4), b in [0, 3), c in [0, 4): the held-out families number 12,
// every a and every c is in 3 of them and every b in 4.
template <class HeldOut>
void expect_twelve_held_out_families_with_every_kind_in_some(HeldOut held_out) {
  int total = 0;
  std::vector<int> a_count(4), b_count(3), c_count(4);
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 3; ++b)
      for (int c = 0; c < 4; ++c)
        if (held_out(a, b, c)) {
          ++total;
          ++a_count[static_cast<std::size_t>(a)];
          ++b_count[static_cast<std::size_t>(b)];
          ++c_count[static_cast<std::size_t>(c)];
        }
  EXPECT_EQ(total, 12);
  for (int n : a_count) EXPECT_EQ(n, 3);
  for (int n : c_count) EXPECT_EQ(n, 3);
  for (int n : b_count) EXPECT_EQ(n, 4);
}

}  // namespace echosight::seg::layout_checks
