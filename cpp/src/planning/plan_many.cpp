#include <atomic>
#include <chrono>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "advplan/planning/rrt_star.hpp"

namespace advplan {

std::uint64_t derive_seed(std::uint64_t base_seed, std::uint64_t index) {
  // splitmix64 of (base, index): well-spread seeds, independent of how queries meet threads.
  std::uint64_t z = base_seed + 0x9E3779B97F4A7C15ULL * (index + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

std::vector<PlanResult> plan_many(const std::vector<PlanningProblem>& problems, const RrtStarSettings& settings,
                                  int threads, std::uint64_t first_index, const StopCondition& stop) {
  if (threads < 1) throw std::invalid_argument("plan_many: threads must be at least 1, got " + std::to_string(threads));
  std::vector<PlanResult> results(problems.size());
  std::atomic<std::size_t> next{0};
  std::atomic<bool> stopping{false};  // once set, for good: the caller asked every query to stop
  const StopCondition query_stop = [&] {
    if (stopping.load(std::memory_order_relaxed)) return true;
    if (stop && stop()) stopping = true;
    return stopping.load(std::memory_order_relaxed);
  };
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto work = [&] {
    for (std::size_t i = next++; i < problems.size(); i = next++) {
      if (query_stop()) {
        results[i].status = PlanStatus::Stopped;
        results[i].stopped = true;
        continue;
      }
      RrtStarSettings query_settings = settings;
      query_settings.seed = derive_seed(settings.seed, first_index + i);
      try {
        results[i] = RrtStar(query_settings).solve(problems[i], stop ? query_stop : StopCondition{});
      } catch (const std::invalid_argument& error) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::make_exception_ptr(std::invalid_argument("query " + std::to_string(i) + ": " + error.what()));
        next = problems.size();  // stop handing out work
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        next = problems.size();  // stop handing out work
      }
    }
  };
  const int n_threads = std::min<int>(threads, static_cast<int>(std::max<std::size_t>(1, problems.size())));
  std::atomic<int> running{n_threads - 1};
  std::vector<std::thread> pool;
  for (int t = 1; t < n_threads; ++t) {
    pool.emplace_back([&] {
      work();
      --running;
    });
  }
  work();
  // The calling thread keeps polling while the others finish: a stop condition that only the
  // caller's thread can answer (Python's signal check) must still be heard.
  while (stop && running.load() > 0) {
    query_stop();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  for (auto& thread : pool) thread.join();
  if (failure) std::rethrow_exception(failure);
  return results;
}

}  // namespace advplan
