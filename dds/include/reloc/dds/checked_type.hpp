#pragma once
// A generated PubSubType whose deserialize never throws. fastddsgen 2.3's code catches only
// NotEnoughMemoryException, so a sample whose encapsulation bytes are wrong (BadParamException) or
// whose lengths make an allocation fail escaped take_next_sample and ended the process (found by
// fuzz_scan_request). Such a sample is dropped, as a truncated one already was.
#include <exception>

#include <fastdds/rtps/common/SerializedPayload.h>

namespace reloc::dds {

template <typename PubSubType>
class CheckedPubSubType : public PubSubType {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return PubSubType::deserialize(payload, data);
    } catch (const std::exception&) {  // fastcdr's exceptions derive from it, as do bad_alloc/length_error
      return false;
    }
  }
};

}  // namespace reloc::dds
