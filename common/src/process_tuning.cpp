#include "spikeservo/common/process_tuning.hpp"

#include <malloc.h>

namespace spikeservo {

void keep_heap_resident() {
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
}

}  // namespace spikeservo
