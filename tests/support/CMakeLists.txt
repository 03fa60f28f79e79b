spikeservo_library(spikeservo_test_support
  SOURCES src/domain_lease.cpp src/shm_files.cpp
  PUBLIC_DEPS Threads::Threads)
