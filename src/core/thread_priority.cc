#include "rgbds/core/thread_priority.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>

namespace rgbds {

bool LowerCurrentThreadPriority(int nice) {
#if defined(__linux__)
  const auto thread = static_cast<id_t>(::syscall(SYS_gettid));
  errno = 0;
  const int current = ::getpriority(PRIO_PROCESS, thread);
  if (current == -1 && errno != 0) return false;
  return ::setpriority(PRIO_PROCESS, thread, current + nice) == 0;
#else
  (void)nice;
  return false;
#endif
}

}  // namespace rgbds
