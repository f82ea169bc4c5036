#pragma once
// The command line of every program (echosightd, the headset, the tools, the soak harness, the
// benchmarks): CLI11 behind a small interface that is compiled once, in cli_app.cpp.
//
// Why a facade: CLI11 2.1 (Debian 12) is header-only, and a file that includes <CLI/CLI.hpp>
// spends about 5 s at -O2 on it alone (its validators are objects defined in the header, and
// its formatter's and config parser's virtual functions are emitted in every file; 2026-12-24,
// this VM: an empty file including it 5.4 s, a main with four options 8.2 s). Eighteen mains
// paid that on every build. The interface keeps CLI11's names and chaining
// (`app.add_option(...)->check(cli::Range(0, 9))->capture_default_str()`), so a main reads as
// it did; parsing, help text and error messages are still CLI11's own.
//
// Contract: an App, its Options and its Checks are used on one thread, before the program
// starts its work; nothing here is on a hot path.
#include <functional>
#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

namespace CLI {
class App;
class Option;
class Validator;
}  // namespace CLI

namespace echosight::cli {

// A value check (CLI11's Validator): Range, IsMember, NonNegativeNumber, PositiveNumber,
// ExistingFile, ExistingDirectory.
class Check {
 public:
  explicit Check(std::shared_ptr<const CLI::Validator> v) : v_(std::move(v)) {}
  const CLI::Validator& validator() const { return *v_; }

 private:
  std::shared_ptr<const CLI::Validator> v_;
};

// [lo, hi], checked in T (instantiated for the integer and floating types the programs use).
template <class T>
Check Range(T lo, T hi);
Check IsMember(std::vector<std::string> names);
Check IsMember(std::initializer_list<int> values);
extern const Check NonNegativeNumber;
extern const Check PositiveNumber;
extern const Check ExistingFile;
extern const Check ExistingDirectory;

// One option or flag of an App; every call returns the option, for chaining.
class Option {
 public:
  explicit Option(CLI::Option* o) : o_(o) {}
  Option* capture_default_str();
  Option* check(const Check& c);
  Option* required(bool value = true);
  Option* excludes(Option* other);
  Option* needs(Option* other);
  Option* delimiter(char c);
  Option* expected(int count);
  // Called with each value given on the command line (CLI11's each).
  Option* each(std::function<void(const std::string&)> f);

 private:
  friend class App;
  CLI::Option* o_;
};

class App {
 public:
  explicit App(std::string description = "", std::string name = "");
  ~App();
  App(const App&) = delete;
  App& operator=(const App&) = delete;

  // Instantiated in cli_app.cpp for the value types the programs use (a new type is a link
  // error there, which names it).
  template <class T>
  Option* add_option(std::string name, T& value, std::string help = "");
  Option* add_flag(std::string name, bool& value, std::string help = "");
  // nullptr when no option has that name.
  Option* get_option(const std::string& name);

  // Parses the command line. Returns -1 when the program should go on; otherwise the exit
  // status after printing: 0 for --help, 2 (usage) for any command-line error (an unknown flag,
  // a malformed or out-of-range value, a missing or excluded option), whose message names the
  // flag. CLI11's own codes (105-115, one per kind of error) would make a script's "was it a
  // usage error?" test depend on the kind.
  int parse(int argc, const char* const* argv);

 private:
  Option* wrap(CLI::Option* o);
  std::unique_ptr<CLI::App> app_;
  std::vector<std::unique_ptr<Option>> options_;
};

}  // namespace echosight::cli

// Parses or returns from main with the status App::parse gives.
#define ECHOSIGHT_CLI_PARSE(app, argc, argv)                                               \
  do {                                                                                     \
    if (const int cli_parse_status_ = (app).parse((argc), (argv)); cli_parse_status_ >= 0) \
      return cli_parse_status_;                                                            \
  } while (0)
