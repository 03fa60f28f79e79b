#pragma once

namespace spikeservo {

// Keeps freed heap memory mapped. On this VM a 4 KiB page fault costs ~15 us, and glibc
// returning memory to the OS and faulting it back made hot loops several times slower
// (shared/notes/platform.md). Call once at the start of every service and benchmark.
void keep_heap_resident();

}  // namespace spikeservo
