spikeservo_library(spikeservo_msg_adapters
  SOURCES src/adapters.cpp
  PUBLIC_DEPS spikeservo_common spikeservo_msgs)

spikeservo_unit_test(msg_adapters_test
  SOURCES test/adapters_test.cpp
  DEPS spikeservo_msg_adapters)
