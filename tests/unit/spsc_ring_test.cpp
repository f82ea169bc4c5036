// SpscRing: capacity, order, wrap-around, close/drain, high water, and a two-thread stress run
// (also built under ThreadSanitizer by tests/CMakeLists.txt).
#include "pipeline/runtime/spsc_ring.h"

#include <gtest/gtest.h>

#include <thread>

using namespace echosight;

TEST(SpscRing, RoundsCapacityUpToPowerOfTwo) {
  SpscRing<int> r(5);
  EXPECT_EQ(r.capacity(), 8u);
  SpscRing<int> one(0);
  EXPECT_EQ(one.capacity(), 1u);
}

TEST(SpscRing, FifoOrderAndFullEmpty) {
  SpscRing<int> r(4);
  EXPECT_EQ(r.front(), nullptr);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(r.try_push(i));
  EXPECT_FALSE(r.try_push(99)) << "a full ring must refuse, not overwrite";
  EXPECT_EQ(r.size(), 4u);
  EXPECT_EQ(r.high_water(), 4u);
  for (int i = 0; i < 4; ++i) {
    ASSERT_NE(r.front(), nullptr);
    EXPECT_EQ(*r.front(), i);
    r.pop();
  }
  EXPECT_EQ(r.front(), nullptr);
}

TEST(SpscRing, WrapsAroundManyTimes) {
  SpscRing<std::uint64_t> r(4);
  std::uint64_t next_out = 0;
  for (std::uint64_t i = 0; i < 1000; ++i) {
    ASSERT_TRUE(r.try_push(i));
    if (i % 3 == 2) {
      while (std::uint64_t* v = r.front()) {
        EXPECT_EQ(*v, next_out++);
        r.pop();
      }
    }
  }
  EXPECT_LE(r.high_water(), 4u);
}

TEST(SpscRing, ClaimPublishInPlace) {
  struct Big {
    int n;
    char pad[1000];
  };
  SpscRing<Big> r(2);
  Big* b = r.claim();
  ASSERT_NE(b, nullptr);
  b->n = 7;
  EXPECT_EQ(r.front(), nullptr) << "nothing is visible before publish()";
  r.publish();
  ASSERT_NE(r.front(), nullptr);
  EXPECT_EQ(r.front()->n, 7);
}

TEST(SpscRing, DrainedOnlyAfterCloseAndEmpty) {
  SpscRing<int> r(2);
  ASSERT_TRUE(r.try_push(1));
  r.close();
  EXPECT_FALSE(r.drained()) << "closed but one message is left";
  r.pop();
  EXPECT_TRUE(r.drained());
}

TEST(SpscRing, DoorbellWakesSleepingConsumer) {
  Doorbell bell;
  SpscRing<int> r(4, &bell);
  std::atomic<int> got{-1};
  std::thread consumer([&] {
    for (;;) {
      const auto tok = bell.token();
      if (int* v = r.front()) {
        got = *v;
        r.pop();
        return;
      }
      bell.wait(tok, 5'000'000'000);  // 5 s: the push must wake it long before
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const TimeNs t0 = monotonic_ns();
  ASSERT_TRUE(r.try_push(42));
  consumer.join();
  EXPECT_EQ(got.load(), 42);
  EXPECT_LT(monotonic_ns() - t0, 2'000'000'000) << "the doorbell did not wake the consumer";
}

TEST(SpscRing, TwoThreadStressKeepsEveryValueInOrder) {
  constexpr std::uint64_t kN = 2'000'000;
  Doorbell cbell, pbell;
  SpscRing<std::uint64_t> r(64, &cbell, &pbell);
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kN;) {
      const auto tok = pbell.token();
      if (r.try_push(i))
        ++i;
      else
        pbell.wait(tok, 1'000'000);
    }
    r.close();
  });
  std::uint64_t expect = 0;
  bool ordered = true;
  for (;;) {
    const auto tok = cbell.token();
    if (std::uint64_t* v = r.front()) {
      ordered = ordered && *v == expect;
      ++expect;
      r.pop();
      continue;
    }
    if (r.drained()) break;
    cbell.wait(tok, 1'000'000);
  }
  producer.join();
  EXPECT_TRUE(ordered);
  EXPECT_EQ(expect, kN);
}
