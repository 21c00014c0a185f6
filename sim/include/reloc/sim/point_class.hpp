#pragma once
// The simulator's point classes: the class ids it writes into labels/NNNNNN.label (PointLabel::cls,
// reloc/io/labels.hpp) and their names (the per-class rows of the evaluation).
#include <cstdint>

namespace reloc {

enum class PointClass : uint16_t {
  kUnknown = 0,
  kGround = 1,
  kBuilding = 2,
  kVegetation = 3,
  kPole = 4,
  kParkedCar = 5,
  kMovingCar = 6,
  kPedestrian = 7,
  kWall = 8,
};
const char* point_class_name(PointClass c);

}  // namespace reloc
