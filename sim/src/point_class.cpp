#include "reloc/sim/point_class.hpp"

namespace reloc {

const char* point_class_name(PointClass c) {
  switch (c) {
    case PointClass::kGround: return "ground";
    case PointClass::kBuilding: return "building";
    case PointClass::kVegetation: return "vegetation";
    case PointClass::kPole: return "pole";
    case PointClass::kParkedCar: return "parked_car";
    case PointClass::kMovingCar: return "moving_car";
    case PointClass::kPedestrian: return "pedestrian";
    case PointClass::kWall: return "wall";
    case PointClass::kUnknown: break;
  }
  return "unknown";
}

}  // namespace reloc
