// Minimal pcap reader for Velodyne captures: enough of Ethernet/VLAN/SLL + IPv4 + UDP to reach the
// payload, bounds-checked at every step (captures come from the field and may be truncated).
#include <cstring>
#include <fstream>
#include <vector>

#include "reloc/client/velodyne.hpp"
#include "reloc/io/io_error.hpp"

namespace reloc::client {

namespace {

uint32_t rd32(const uint8_t* p, bool swap) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return swap ? __builtin_bswap32(v) : v;
}
uint16_t be16(const uint8_t* p) { return static_cast<uint16_t>((p[0] << 8) | p[1]); }

constexpr uint32_t kLinkEthernet = 1, kLinkLinuxSll = 113, kLinkRaw = 101;

// Returns the UDP payload inside one captured frame, or false.
bool udp_payload(const uint8_t* f, std::size_t n, uint32_t link, uint16_t dst_port, const uint8_t*& payload,
                 std::size_t& len) {
  std::size_t off = 0;
  uint16_t ethertype = 0x0800;
  if (link == kLinkEthernet) {
    if (n < 14) return false;
    ethertype = be16(f + 12);
    off = 14;
    while (ethertype == 0x8100 || ethertype == 0x88A8) {  // VLAN tags
      if (n < off + 4) return false;
      ethertype = be16(f + off + 2);
      off += 4;
    }
  } else if (link == kLinkLinuxSll) {
    if (n < 16) return false;
    ethertype = be16(f + 14);
    off = 16;
  } else if (link != kLinkRaw) {
    return false;
  }
  if (ethertype != 0x0800 || n < off + 20) return false;
  const uint8_t* ip = f + off;
  if ((ip[0] >> 4) != 4) return false;
  const std::size_t ihl = static_cast<std::size_t>(ip[0] & 0x0F) * 4;
  if (ihl < 20 || ip[9] != 17) return false;  // 17 = UDP
  if ((be16(ip + 6) & 0x3FFF) != 0) return false;  // IP fragments: not a whole datagram
  off += ihl;
  if (n < off + 8) return false;
  const uint8_t* udp = f + off;
  const uint16_t dport = be16(udp + 2);
  const std::size_t ulen = be16(udp + 4);
  if (dst_port != 0 && dport != dst_port) return false;
  if (ulen < 8 || n < off + ulen) return false;
  payload = udp + 8;
  len = ulen - 8;
  return true;
}

}  // namespace

PcapStats read_pcap_udp(const std::string& path, uint16_t dst_port,
                        const std::function<void(const uint8_t*, std::size_t)>& on_payload) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path, 0, "cannot open pcap file");
  uint8_t gh[24];
  if (!in.read(reinterpret_cast<char*>(gh), 24)) throw IoError(path, 0, "too short for a pcap header");
  uint32_t magic;
  std::memcpy(&magic, gh, 4);
  bool swap = false;
  if (magic == 0xa1b2c3d4 || magic == 0xa1b23c4d)
    swap = false;
  else if (magic == 0xd4c3b2a1 || magic == 0x4d3cb2a1)
    swap = true;
  else
    throw IoError(path, 0, "not a pcap file (pcapng is not supported; convert with editcap -F pcap)");
  const uint32_t snaplen = rd32(gh + 16, swap);
  const uint32_t link = rd32(gh + 20, swap);
  if (link != kLinkEthernet && link != kLinkLinuxSll && link != kLinkRaw)
    throw IoError(path, 0, "unsupported pcap link type " + std::to_string(link));
  // Cap a record at 256 KiB whatever the header claims: a corrupt length must not allocate GBs.
  const uint32_t max_rec = std::min<uint32_t>(snaplen == 0 ? 262144u : snaplen, 262144u);
  PcapStats st;
  std::vector<uint8_t> buf;
  uint8_t rh[16];
  while (in.read(reinterpret_cast<char*>(rh), 16)) {
    const uint32_t incl = rd32(rh + 8, swap);
    if (incl > max_rec)
      throw IoError(path, 0, "record " + std::to_string(st.records) + " claims " + std::to_string(incl) + " bytes");
    buf.resize(incl);
    if (!in.read(reinterpret_cast<char*>(buf.data()), incl)) break;  // truncated last record
    ++st.records;
    const uint8_t* payload = nullptr;
    std::size_t len = 0;
    if (udp_payload(buf.data(), buf.size(), link, dst_port, payload, len)) {
      ++st.udp_payloads;
      on_payload(payload, len);
    } else {
      ++st.skipped;
    }
  }
  return st;
}

}  // namespace reloc::client
