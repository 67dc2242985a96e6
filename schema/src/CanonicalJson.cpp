#include "granular/schema/CanonicalJson.hpp"

#include <algorithm>
#include <boost/json.hpp>
#include <cmath>
#include <utility>
#include <vector>

#include "granular/schema/NumberText.hpp"

namespace granular::schema {
namespace json = boost::json;

namespace {

void appendJson(std::string& out, const json::value& v, bool sortKeys);

void appendArray(std::string& out, const json::array& a, bool sortKeys) {
  out += '[';
  bool first = true;
  for (const auto& e : a) {
    if (!first) out += ',';
    first = false;
    appendJson(out, e, sortKeys);
  }
  out += ']';
}

void appendObject(std::string& out, const json::object& o, bool sortKeys) {
  std::vector<std::pair<std::string_view, const json::value*>> items;
  items.reserve(o.size());
  for (const auto& [k, e] : o) items.emplace_back(k, &e);
  if (sortKeys) {
    std::sort(items.begin(), items.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
  }
  out += '{';
  bool first = true;
  for (const auto& [k, e] : items) {
    if (!first) out += ',';
    first = false;
    out += json::serialize(json::string_view(k.data(), k.size()));
    out += ':';
    appendJson(out, *e, sortKeys);
  }
  out += '}';
}

void appendJson(std::string& out, const json::value& v, bool sortKeys) {
  switch (v.kind()) {
    case json::kind::null:
      out += "null";
      break;
    case json::kind::bool_:
      out += v.get_bool() ? "true" : "false";
      break;
    case json::kind::int64:
      out += std::to_string(v.get_int64());
      break;
    case json::kind::uint64:
      out += std::to_string(v.get_uint64());
      break;
    case json::kind::double_:
      // JSON has no NaN or infinity; the parser never produces them, computed values might
      if (std::isfinite(v.get_double())) {
        appendShortest(out, v.get_double());
      } else {
        out += "null";
      }
      break;
    case json::kind::string:
      out += json::serialize(v);
      break;
    case json::kind::array:
      appendArray(out, v.get_array(), sortKeys);
      break;
    case json::kind::object:
      appendObject(out, v.get_object(), sortKeys);
      break;
  }
}

}  // namespace

std::string canonicalText(const json::value& value) {
  std::string out;
  appendJson(out, value, true);
  return out;
}

std::string jsonText(const json::value& value) {
  std::string out;
  appendJson(out, value, false);
  return out;
}

}  // namespace granular::schema
