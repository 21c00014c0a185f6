#include "reloc/core/localize_result.hpp"

namespace reloc {

const char* localize_status_name(LocalizeStatus status) {
  switch (status) {
    case LocalizeStatus::kOk: return "ok";
    case LocalizeStatus::kNoPose: return "no_pose";
    case LocalizeStatus::kBadInput: return "bad_input";
    case LocalizeStatus::kUnknownScene: return "unknown_scene";
    case LocalizeStatus::kInternal: return "internal";
  }
  return "unknown";
}

}  // namespace reloc
