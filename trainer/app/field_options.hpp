#pragma once
// Command-line options from a config's field table (reloc/io/config_fields.hpp): each field with a
// flag becomes an option that writes its JSON key into an overrides object, which the config
// parser then checks like a config file. One definition per field, so the CLI never drifts.
#include <CLI/CLI.hpp>

#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

#include "reloc/io/config_fields.hpp"

namespace reloc::trainer {

template <class Config>
void add_field_options(CLI::App& app, const Config& defaults, const std::shared_ptr<nlohmann::json>& overrides) {
  visit_fields(defaults, [&](const Field& f, const auto& member, const Range& = {}) {
    using M = std::decay_t<decltype(member)>;
    const std::string flag = f.flag, key = f.key;
    if (flag.empty()) return;
    if constexpr (std::is_same_v<M, bool>) {
      const bool value = flag.rfind("--no-", 0) != 0;
      app.add_flag_callback(
          flag, [overrides, key, value] { (*overrides)[key] = value; }, f.help);
    } else if constexpr (config_detail::is_named_enum<M>::value) {
      std::vector<std::string> names;
      for (const auto& entry : EnumNames<M>::names) names.emplace_back(entry.second);
      app.add_option_function<std::string>(
             flag, [overrides, key](const std::string& name) { (*overrides)[key] = name; }, f.help)
          ->check(CLI::IsMember(names));
    } else if constexpr (!config_detail::has_fields<M>::value) {
      app.add_option_function<M>(
          flag, [overrides, key](const M& value) { (*overrides)[key] = value; }, f.help);
    }
  });
}

}  // namespace reloc::trainer
