#include "core/thread_priority.h"

#if defined(__linux__)
#include <pthread.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

namespace pipeslam {

void LowerThisThreadsPriority(int steps) {
#if defined(__linux__)
  const auto tid = static_cast<id_t>(syscall(SYS_gettid));
  const int now = getpriority(PRIO_PROCESS, tid);
  setpriority(PRIO_PROCESS, tid, now + steps);
#else
  (void)steps;
#endif
}

void NameThisThread(const char* name) {
#if defined(__linux__)
  char kept[16] = {};
  for (int i = 0; i < 15 && name[i] != '\0'; ++i) kept[i] = name[i];
  pthread_setname_np(pthread_self(), kept);
#else
  (void)name;
#endif
}

}  // namespace pipeslam
