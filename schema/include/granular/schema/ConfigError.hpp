#pragma once
/// The one exception for bad configuration: it names the field.

#include <stdexcept>
#include <string>

namespace granular::schema {

/// Thrown when a parameter is missing, of the wrong type or out of range. `field()` is the
/// dotted spec path ("settle.max_time", "box"); `what()` a sentence for people that names
/// the value and the rule, e.g. "mu = -0.1 must be >= 0".
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string field, const std::string& message)
      : std::runtime_error(message), m_field(std::move(field)) {}
  const std::string& field() const noexcept { return m_field; }

 private:
  std::string m_field;
};

}  // namespace granular::schema
