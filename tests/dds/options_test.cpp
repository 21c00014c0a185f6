// The shared DDS command-line options: --domain defaults to $RELOC_DOMAIN, range-checked.
#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <cstdlib>

#include "reloc/dds/participant.hpp"

namespace {

int parsed_domain(const char* env, const std::string& args) {
  if (env)
    ::setenv("RELOC_DOMAIN", env, 1);
  else
    ::unsetenv("RELOC_DOMAIN");
  CLI::App app;
  reloc::dds::DdsConfig c;
  reloc::dds::add_dds_options(app, c);
  app.parse(args);
  ::unsetenv("RELOC_DOMAIN");
  return c.domain;
}

}  // namespace

TEST(DdsOptions, DomainDefaultsToTheEnvironment) {
  EXPECT_EQ(parsed_domain(nullptr, ""), 0);
  EXPECT_EQ(parsed_domain("42", ""), 42);
  EXPECT_EQ(parsed_domain("42", "--domain 7"), 7);  // the flag wins
  EXPECT_THROW(parsed_domain("300", ""), CLI::ValidationError);
  EXPECT_THROW(parsed_domain("x", ""), CLI::ParseError);
  EXPECT_THROW(parsed_domain(nullptr, "--domain 233"), CLI::ValidationError);
}
