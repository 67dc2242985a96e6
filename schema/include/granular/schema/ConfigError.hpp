#pragma once
/// The one exception for bad configuration (it names the field), and LabelledError, the shape
/// of every project exception that carries one label beside its message (a field, a code).

#include <stdexcept>
#include <string>
#include <utility>

namespace granular::schema {

/// An exception of type Base (std::runtime_error, std::invalid_argument, ...) with one label
/// for programs beside what() for people: the field of a ConfigError, the code of a
/// LammpsError.
template <class Base>
class LabelledError : public Base {
 public:
  LabelledError(std::string label, const std::string& message)
      : Base(message), m_label(std::move(label)) {}

 protected:
  /// The label given at construction; subclasses expose it under their own name.
  const std::string& label() const noexcept { return m_label; }

 private:
  std::string m_label;
};

/// Thrown when a parameter is missing, of the wrong type or out of range. `field()` is the
/// dotted spec path ("settle.max_time", "box"); `what()` a sentence for people that names
/// the value and the rule, e.g. "mu = -0.1 must be >= 0".
class ConfigError : public LabelledError<std::runtime_error> {
 public:
  using LabelledError::LabelledError;
  /// The dotted spec path of the bad parameter.
  const std::string& field() const noexcept { return label(); }
};

}  // namespace granular::schema
