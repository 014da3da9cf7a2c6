#pragma once
/// @file workers.hpp
/// The one way this project runs work on several threads: a worker function
/// that takes items from a shared counter until none is left, on the calling
/// thread and on up to `threads - 1` more.

#include <functional>

namespace switchtune {

/// Runs `worker` on the calling thread and on up to `threads - 1` new ones,
/// and joins them. A thread that cannot be started (std::system_error: a
/// process thread limit, no memory for its stack) ends the starting, not the
/// run: the threads that did start share the work (each worker takes items
/// until none is left), so the results are the same. Exceptions of `worker`
/// are the caller's to keep inside it. @returns how many threads ran it (>= 1).
int run_workers(int threads, const std::function<void()>& worker);

}  // namespace switchtune
