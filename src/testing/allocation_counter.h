#pragma once

// Counts heap allocations made between Start and Stop, by replacing the
// global operator new of the test binary that links allocation_counter.cc.
// For the "a warm frame allocates nothing" contracts.

namespace retrace::testing {

void StartCountingAllocations();
// Allocations since StartCountingAllocations().
long StopCountingAllocations();

}  // namespace retrace::testing
