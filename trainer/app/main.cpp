// reloc_trainer: training jobs (run), the DDS training service (serve) and its client (submit).
#include <CLI/CLI.hpp>

#include <vector>

#include "commands.hpp"
#include "reloc/io/log.hpp"

int main(int argc, char** argv) {
  CLI::App app{"ReLoc trainer: stage 0 (backbone), stage 1 (global head), stage 2 (LFE + regressor)"};
  app.require_subcommand(1);
  std::string log_level;
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error (default $RELOC_LOG_LEVEL or info)");
  std::vector<reloc::trainer::Command> cmds{reloc::trainer::add_run_command(app)};
#ifdef RELOC_TRAINER_WITH_DDS
  cmds.push_back(reloc::trainer::add_serve_command(app));
  cmds.push_back(reloc::trainer::add_submit_command(app));
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  reloc::setup_logging(log_level, "reloc_trainer");
  for (auto& [sub, fn] : cmds)
    if (sub->parsed()) return fn();
  return 2;
}
