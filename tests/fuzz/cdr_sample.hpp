// A fuzzer's bytes as one DDS sample's serialized payload, through the type every reader registers.
#pragma once

#include <cstdint>
#include <cstring>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "reloc/dds/checked_type.hpp"

namespace reloc::fuzz {

// False where the deserializer refuses the bytes (the reader drops the sample).
template <typename PubSubType, typename Sample>
bool deserialize_sample(const uint8_t* data, size_t size, Sample& out) {
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(size));
  if (size > 0) std::memcpy(payload.data, data, size);
  payload.length = static_cast<uint32_t>(size);
  reloc::dds::CheckedPubSubType<PubSubType> type;
  return type.deserialize(&payload, &out);
}

}  // namespace reloc::fuzz
