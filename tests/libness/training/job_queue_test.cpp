// SPDX-License-Identifier: MIT
// Tests of the bounded JobQueue: FIFO order, Push blocking when full, Stop waking blocked
// producers and consumers (no deadlock), invalid Jobs after Stop.
#include "libness/src/training/job_queue.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

namespace ness::training {
namespace {

using namespace std::chrono_literals;

TEST(JobQueue, FifoOrderAcrossThreads) {
  JobQueue<int> q(3);
  std::thread producer([&] {
    for (int i = 0; i < 1000; ++i) ASSERT_TRUE(q.Push(i));
  });
  for (int i = 0; i < 1000; ++i) {
    auto job = q.Pop();
    ASSERT_TRUE(job.IsValid());
    EXPECT_EQ(job.Data(), i);
    EXPECT_LE(q.Size(), 3u);
  }
  producer.join();
}

TEST(JobQueue, PushBlocksWhenFull) {
  JobQueue<int> q(2);
  ASSERT_TRUE(q.Push(1));
  ASSERT_TRUE(q.Push(2));
  std::atomic<bool> third_done{false};
  std::thread producer([&] {
    q.Push(3);
    third_done = true;
  });
  std::this_thread::sleep_for(100ms);
  EXPECT_FALSE(third_done);  // still blocked: the queue holds 2
  EXPECT_EQ(q.Size(), 2u);
  EXPECT_EQ(q.Pop().Data(), 1);
  producer.join();
  EXPECT_TRUE(third_done);
  EXPECT_EQ(q.Pop().Data(), 2);
  EXPECT_EQ(q.Pop().Data(), 3);
}

TEST(JobQueue, StopWakesBlockedPushAndPop) {
  JobQueue<int> full(1);
  ASSERT_TRUE(full.Push(0));
  JobQueue<int> empty(1);
  std::atomic<int> push_result{-1};
  std::atomic<int> pop_valid{-1};
  std::thread producer([&] { push_result = full.Push(1) ? 1 : 0; });
  std::thread consumer([&] { pop_valid = empty.Pop().IsValid() ? 1 : 0; });
  std::this_thread::sleep_for(50ms);
  full.Stop();
  empty.Stop();
  producer.join();
  consumer.join();
  EXPECT_EQ(push_result, 0);
  EXPECT_EQ(pop_valid, 0);
  EXPECT_FALSE(full.Pop().IsValid());
  EXPECT_FALSE(full.Push(5));
  full.Stop();  // idempotent
}

}  // namespace
}  // namespace ness::training
