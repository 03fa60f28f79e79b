#pragma once
// The main() of every spikeservo benchmark: heap kept resident (page faults cost ~15 us on this
// VM, shared/notes/platform.md), then Google Benchmark as usual. Include after <benchmark/benchmark.h>.

#include "spikeservo/common/process_tuning.hpp"

#define SPIKESERVO_BENCHMARK_MAIN()             \
  int main(int argc, char** argv) {             \
    spikeservo::keep_heap_resident();           \
    benchmark::Initialize(&argc, argv);         \
    benchmark::RunSpecifiedBenchmarks();        \
    benchmark::Shutdown();                      \
    return 0;                                   \
  }
