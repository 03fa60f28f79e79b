# A foreign DDS user: Eclipse Cyclone DDS (Debian's cyclonedds-dev and its idlc), with types
# generated from idl/ at build time, against the real services (docs/interop.md).
find_package(CycloneDDS REQUIRED)
file(GLOB interop_idl CONFIGURE_DEPENDS ${SPIKESERVO_SOURCE_DIR}/idl/spikeservo/msg/*.idl)
idlc_generate(TARGET spikeservo_cyclone_msgs FILES ${interop_idl} INCLUDES ${SPIKESERVO_SOURCE_DIR}/idl
              BASE_DIR ${SPIKESERVO_SOURCE_DIR}/idl DEFAULT_EXTENSIBILITY final)
add_executable(spikeservo_cyclone_client cyclone_client.c)
target_link_libraries(spikeservo_cyclone_client PRIVATE spikeservo_cyclone_msgs CycloneDDS::ddsc)
