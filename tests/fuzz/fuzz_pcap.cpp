// A Velodyne capture file (reloc_client replay --pcap): any bytes are read to their end or refused
// with IoError; every payload handed on lies inside the file.
#include <cstdlib>

#include "fuzz_file.hpp"
#include "reloc/client/velodyne.hpp"
#include "reloc/io/io_error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = reloc::fuzz::to_temp_file(data, size, ".pcap");
  try {
    std::size_t bytes = 0;
    const auto stats = reloc::client::read_pcap_udp(path, 0, [&](const uint8_t* payload, std::size_t n) {
      if (n > 0 && payload == nullptr) std::abort();
      bytes += n;
      for (auto m : {reloc::client::VelodyneModel::kVlp16, reloc::client::VelodyneModel::kHdl32e})
        reloc::client::decode_velodyne_packet(payload, n, m);
    });
    if (bytes > size || stats.udp_payloads > stats.records) std::abort();
  } catch (const reloc::IoError&) {
  }
  return 0;
}
