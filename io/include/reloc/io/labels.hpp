#pragma once
// Per-point labels of a dataset scan (labels/NNNNNN.label: uint16 class id + uint16 flags per
// point). The class ids are the simulator's (reloc/sim/point_class.hpp); the file format and the
// dynamic flag are read and written here.
#include <cstdint>

namespace reloc {

constexpr uint16_t kLabelDynamicFlag = 1;

struct PointLabel {
  uint16_t cls = 0;
  uint16_t flags = 0;
  bool dynamic() const { return (flags & kLabelDynamicFlag) != 0; }
};

}  // namespace reloc
