#include "core/thread_priority.h"

#include <gtest/gtest.h>
#include <pthread.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <string>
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

std::string ThisThreadsName() {
  char name[64] = {};
  pthread_getname_np(pthread_self(), name, sizeof(name));
  return name;
}

// A thread's name is what perf, top -H and gdb show: the first 15 characters are kept (Linux's
// limit; a longer name would otherwise be refused whole), and the thread that started it keeps
// its own.
TEST(ThreadName, NamesOnlyTheCallingThreadAndKeepsFifteenCharacters) {
  const std::string before = ThisThreadsName();
  std::string short_name, long_name;
  std::thread named([&] {
    NameThisThread("icp-peer");
    short_name = ThisThreadsName();
    NameThisThread("a-name-of-twenty-chars");
    long_name = ThisThreadsName();
  });
  named.join();
  EXPECT_EQ(short_name, "icp-peer");
  EXPECT_EQ(long_name, "a-name-of-twent");
  EXPECT_EQ(ThisThreadsName(), before);
}

}  // namespace
}  // namespace pipeslam
