#pragma once

namespace rgbds {

// Lowers the calling thread's scheduling priority by `nice` steps (Linux: each thread has its own
// nice value), so that background work (global bundle adjustment, loop closing) yields the CPU to
// tracking when the cores are busy. Returns false, changing nothing, where the system refuses.
bool LowerCurrentThreadPriority(int nice);

}  // namespace rgbds
