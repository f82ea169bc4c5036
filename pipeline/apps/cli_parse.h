#pragma once
// ECHOSIGHT_CLI_PARSE(app, argc, argv): CLI11_PARSE with the exit status every tool documents:
// --help (and --version) print and exit 0; any other command-line error (an unknown flag, a
// malformed or out-of-range value, a missing or excluded option) prints CLI11's message, which
// names the flag, and exits 2 (usage). CLI11's own codes (105-115, one per kind of error)
// would make a script's "was it a usage error?" test depend on the kind.
#include <CLI/CLI.hpp>

namespace echosight {

inline int cli_usage_exit(const CLI::App& app, const CLI::ParseError& e) {
  return app.exit(e) == 0 ? 0 : 2;
}

}  // namespace echosight

#define ECHOSIGHT_CLI_PARSE(app, argc, argv)                     \
  try {                                                          \
    (app).parse((argc), (argv));                                 \
  } catch (const CLI::ParseError& cli_parse_error_) {            \
    return ::echosight::cli_usage_exit((app), cli_parse_error_); \
  }
