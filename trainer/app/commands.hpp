#pragma once
// Sub-commands of reloc_trainer (run is always built; serve/submit need RELOC_WITH_DDS). Each
// registers its options and returns what to run once parsing (and logging set-up) is done.
#include <functional>
#include <utility>

namespace CLI {
class App;
}

namespace reloc::trainer {

using Command = std::pair<CLI::App*, std::function<int()>>;
Command add_run_command(CLI::App& app);
#ifdef RELOC_TRAINER_WITH_DDS
Command add_serve_command(CLI::App& app);
Command add_submit_command(CLI::App& app);
#endif

}  // namespace reloc::trainer
