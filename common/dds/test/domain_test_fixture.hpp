#pragma once
// A test with a DDS domain of its own (a lease, so that parallel tests never share one) and
// participants on it.

#include "spikeservo/dds/participant.hpp"
#include "spikeservo/testing/domain_lease.hpp"

#include <gtest/gtest.h>

#include <string>

namespace spikeservo::dds {

class DomainTest : public ::testing::Test {
 protected:
  [[nodiscard]] ParticipantOptions options(const std::string& name) const {
    ParticipantOptions o;
    o.domain_id = lease_.id();
    o.name = name;
    return o;
  }
  testing::DomainLease lease_;
};

}  // namespace spikeservo::dds
