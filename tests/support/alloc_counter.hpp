#pragma once
// Counts heap allocations made by the current thread between start() and stop().
#include <cstddef>

namespace safetrack::test {

class AllocationCounter {
 public:
  AllocationCounter();   ///< starts counting on this thread
  ~AllocationCounter();  ///< stops counting
  AllocationCounter(const AllocationCounter&) = delete;
  AllocationCounter& operator=(const AllocationCounter&) = delete;
  std::size_t allocations() const;
};

}  // namespace safetrack::test
