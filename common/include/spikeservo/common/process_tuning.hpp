#pragma once

#include <optional>
#include <string>
#include <vector>

namespace spikeservo {

// Keeps freed heap memory mapped. On this VM a 4 KiB page fault costs ~15 us, and glibc
// returning memory to the OS and faulting it back made hot loops several times slower
// (shared/notes/platform.md). Call once at the start of every service and benchmark.
void keep_heap_resident();

// Raises the scheduling niceness of every thread of this process to at least `niceness` [0, 19];
// a thread already nicer keeps its own (only CAP_SYS_NICE could lower it). Threads started later
// inherit it: Linux keeps niceness per thread, and a new thread takes its creator's. A process
// that leads its own session (as deploy/up.sh starts every service) also raises its autogroup's
// niceness, which is what weighs it against other sessions when the kernel groups by session
// (sched(7), /proc/sys/kernel/sched_autogroup_enabled). For a process the control loop must never
// wait for, such as the live viewer: on busy CPUs the loop's services get the larger share.
// Returns "" or why it failed, leaving the rest as it was.
std::string lower_process_priority(int niceness);

// The niceness of each thread of process `pid` (0: this process), in /proc's order; empty when
// its threads cannot be read (it ended, or is another user's).
std::vector<int> thread_niceness(int pid = 0);

// The niceness of the autogroup of process `pid` (0: this one); nullopt when the kernel has no
// autogroups, the process is in the kernel's default one, or it cannot be read. With
// sched_autogroup_enabled=0 the value still reads, and weighs nothing.
std::optional<int> autogroup_niceness(int pid = 0);

}  // namespace spikeservo
