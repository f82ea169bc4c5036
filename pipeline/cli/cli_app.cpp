#include "pipeline/cli/cli_app.h"

#include <CLI/CLI.hpp>
#include <cstddef>
#include <cstdint>

namespace echosight::cli {

template <class T>
Check Range(T lo, T hi) {
  return Check(std::make_shared<const CLI::Range>(lo, hi));
}
template Check Range<int>(int, int);
template Check Range<unsigned>(unsigned, unsigned);
template Check Range<long>(long, long);
template Check Range<long long>(long long, long long);
template Check Range<unsigned long>(unsigned long, unsigned long);
template Check Range<unsigned long long>(unsigned long long, unsigned long long);
template Check Range<float>(float, float);
template Check Range<double>(double, double);

Check IsMember(std::vector<std::string> names) {
  return Check(std::make_shared<const CLI::IsMember>(std::move(names)));
}
Check IsMember(std::initializer_list<int> values) {
  return Check(std::make_shared<const CLI::IsMember>(std::vector<int>(values)));
}
const Check NonNegativeNumber(std::make_shared<const CLI::Validator>(CLI::NonNegativeNumber));
const Check PositiveNumber(std::make_shared<const CLI::Validator>(CLI::PositiveNumber));
const Check ExistingFile(std::make_shared<const CLI::Validator>(CLI::ExistingFile));
const Check ExistingDirectory(std::make_shared<const CLI::Validator>(CLI::ExistingDirectory));

Option* Option::capture_default_str() {
  o_->capture_default_str();
  return this;
}
Option* Option::check(const Check& c) {
  o_->check(c.validator());
  return this;
}
Option* Option::required(bool value) {
  o_->required(value);
  return this;
}
Option* Option::excludes(Option* other) {
  o_->excludes(other->o_);
  return this;
}
Option* Option::needs(Option* other) {
  o_->needs(other->o_);
  return this;
}
Option* Option::delimiter(char c) {
  o_->delimiter(c);
  return this;
}
Option* Option::expected(int count) {
  o_->expected(count);
  return this;
}
Option* Option::each(std::function<void(const std::string&)> f) {
  o_->each(std::move(f));
  return this;
}

App::App(std::string description, std::string name)
    : app_(std::make_unique<CLI::App>(std::move(description), std::move(name))) {}
App::~App() = default;

Option* App::wrap(CLI::Option* o) {
  options_.push_back(std::make_unique<Option>(o));
  return options_.back().get();
}

template <class T>
Option* App::add_option(std::string name, T& value, std::string help) {
  return wrap(app_->add_option(std::move(name), value, std::move(help)));
}
template Option* App::add_option<int>(std::string, int&, std::string);
template Option* App::add_option<unsigned>(std::string, unsigned&, std::string);
template Option* App::add_option<long>(std::string, long&, std::string);
template Option* App::add_option<long long>(std::string, long long&, std::string);
template Option* App::add_option<unsigned long>(std::string, unsigned long&, std::string);
template Option* App::add_option<unsigned long long>(std::string, unsigned long long&, std::string);
template Option* App::add_option<std::uint16_t>(std::string, std::uint16_t&, std::string);
template Option* App::add_option<float>(std::string, float&, std::string);
template Option* App::add_option<double>(std::string, double&, std::string);
template Option* App::add_option<std::string>(std::string, std::string&, std::string);
template Option* App::add_option<std::vector<std::string>>(std::string, std::vector<std::string>&,
                                                           std::string);
template Option* App::add_option<std::vector<double>>(std::string, std::vector<double>&,
                                                      std::string);
template Option* App::add_option<std::vector<int>>(std::string, std::vector<int>&, std::string);
template Option* App::add_option<std::vector<unsigned long>>(std::string,
                                                             std::vector<unsigned long>&,
                                                             std::string);

Option* App::add_flag(std::string name, bool& value, std::string help) {
  return wrap(app_->add_flag(std::move(name), value, std::move(help)));
}

Option* App::get_option(const std::string& name) {
  CLI::Option* o = app_->get_option_no_throw(name);
  if (o == nullptr) return nullptr;
  for (const auto& w : options_)
    if (w->o_ == o) return w.get();
  return wrap(o);
}

int App::parse(int argc, const char* const* argv) {
  try {
    app_->parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app_->exit(e) == 0 ? 0 : 2;
  }
  return -1;
}

}  // namespace echosight::cli
