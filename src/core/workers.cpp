#include "switchtune/core/workers.hpp"

#include <system_error>
#include <thread>
#include <vector>

namespace switchtune {

int run_workers(int threads, const std::function<void()>& worker) {
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) {
    try {
      pool.emplace_back(worker);
    } catch (const std::system_error&) {
      break;  // no more threads to be had: the started ones (and this one) do the work
    }
  }
  worker();
  for (std::thread& th : pool) th.join();
  return 1 + static_cast<int>(pool.size());
}

}  // namespace switchtune
