#pragma once
// Counts operator new calls of the current thread while counting is on (alloc_count.cpp replaces
// the global operator new; it lives in its own file so the replacement is never inlined).
#include <cstdint>

namespace bench {
void count_allocations(bool on);
std::uint64_t allocations();
}  // namespace bench
