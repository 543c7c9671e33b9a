#pragma once

// The planner's one way of running independent tasks: body(i) for i in
// [0, n) on `threads` threads (0: all cores) in a task arena of their own,
// or in order on the calling thread for one. Each task must write only its
// own result slot, so any thread count gives the same results.

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace cairn::planning {

template <typename Body>
void RunParallel(int n, int threads, const Body& body) {
  const int concurrency = threads > 0 ? threads : tbb::this_task_arena::max_concurrency();
  if (concurrency <= 1) {
    for (int i = 0; i < n; ++i) body(i);
    return;
  }
  tbb::task_arena arena(concurrency);
  arena.execute([&] { tbb::parallel_for(0, n, 1, [&](int i) { body(i); }); });
}

}  // namespace cairn::planning
