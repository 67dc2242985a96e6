#include "SeedAggregate.hpp"

#include <boost/json.hpp>
#include <cmath>

namespace granular::server {

namespace json = boost::json;

namespace {

bool numeric(const json::value& v) { return v.is_number() || v.is_bool(); }

double toNumber(const json::value& v) {
  if (v.is_bool()) return v.get_bool() ? 1.0 : 0.0;
  return v.to_number<double>();
}

/// Mean and standard error of x; stderr null when fewer than two samples.
std::pair<json::value, json::value> meanAndError(const std::vector<double>& x) {
  double sum = 0.0;
  for (double v : x) sum += v;
  const double n = static_cast<double>(x.size());
  const double mean = sum / n;
  if (!std::isfinite(mean)) return {nullptr, nullptr};
  if (x.size() < 2) return {mean, nullptr};
  double squares = 0.0;
  for (double v : x) squares += (v - mean) * (v - mean);
  return {mean, std::sqrt(squares / (n - 1.0)) / std::sqrt(n)};
}

}  // namespace

json::value aggregateSamples(const std::vector<const json::value*>& samples) {
  if (samples.empty()) return nullptr;
  const json::value& first = *samples.front();
  const auto n = static_cast<std::int64_t>(samples.size());
  bool allNumeric = true;
  bool allObjects = true;
  bool allArrays = first.is_array();
  for (const json::value* s : samples) {
    allNumeric = allNumeric && numeric(*s);
    allObjects = allObjects && s->is_object();
    allArrays = allArrays && s->is_array() && s->get_array().size() == first.get_array().size();
  }
  if (allNumeric) {
    std::vector<double> x;
    for (const json::value* s : samples) x.push_back(toNumber(*s));
    auto [mean, error] = meanAndError(x);
    return json::object{{"mean", mean}, {"stderr", error}, {"n", n}};
  }
  if (allObjects) {
    json::object out;
    for (const auto& [key, value] : first.get_object()) {
      std::vector<const json::value*> sub;
      for (const json::value* s : samples) {
        if (const json::value* v = s->get_object().if_contains(key)) sub.push_back(v);
      }
      if (sub.size() == samples.size()) out[key] = aggregateSamples(sub);
    }
    return out;
  }
  if (allArrays) {
    const std::size_t length = first.get_array().size();
    bool numericArrays = true;
    for (const json::value* s : samples) {
      for (const auto& e : s->get_array()) numericArrays = numericArrays && numeric(e);
    }
    if (numericArrays) {
      json::array means;
      json::array errors;
      for (std::size_t k = 0; k < length; ++k) {
        std::vector<double> x;
        for (const json::value* s : samples) x.push_back(toNumber(s->get_array()[k]));
        auto [mean, error] = meanAndError(x);
        means.push_back(mean);
        errors.push_back(error);
      }
      return json::object{{"mean", means}, {"stderr", errors}, {"n", n}};
    }
    json::array out;
    for (std::size_t k = 0; k < length; ++k) {
      std::vector<const json::value*> sub;
      for (const json::value* s : samples) sub.push_back(&s->get_array()[k]);
      out.push_back(aggregateSamples(sub));
    }
    return out;
  }
  for (const json::value* s : samples) {
    if (*s != first) return nullptr;
  }
  return first;
}

}  // namespace granular::server
