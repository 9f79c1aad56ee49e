#include "core/thread_priority.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <thread>

namespace pipeslam {
namespace {

int ThisThreadsNice() { return getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid))); }

// The background thread's nice value goes up by the steps (to Linux's ceiling of 19); the
// thread that started it keeps its own.
TEST(ThreadPriority, LowersOnlyTheCallingThread) {
  const int before = ThisThreadsNice();
  int inside = 0;
  std::thread background([&] {
    LowerThisThreadsPriority(kBackgroundNice);
    inside = ThisThreadsNice();
  });
  background.join();
  EXPECT_EQ(inside, std::min(before + kBackgroundNice, 19));
  EXPECT_EQ(ThisThreadsNice(), before);
}

}  // namespace
}  // namespace pipeslam
