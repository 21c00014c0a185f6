#pragma once
// The per-robot tracker's command-line options, one definition for every program that tracks
// (reloc_localize --track, reloc_server).

#include <string>

#include "reloc/core/pose_tracker.hpp"

namespace CLI {
class App;
}

namespace reloc {

// --track-scale, --track-min-sigma-t/-r, --track-gate, --track-relocalize-after/-independence,
// --track-lost-after, --track-prior-radius; `when` prefixes each help line (e.g. "--track: ").
void add_tracker_options(CLI::App& app, TrackerParams& p, const std::string& when = "");

}  // namespace reloc
