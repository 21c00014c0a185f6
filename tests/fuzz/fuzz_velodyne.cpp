#include "reloc/client/velodyne.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // The decoder promises never to throw and never to read past `size`.
  for (auto m : {reloc::client::VelodyneModel::kVlp16, reloc::client::VelodyneModel::kHdl32e})
    reloc::client::decode_velodyne_packet(data, size, m);
  return 0;
}
