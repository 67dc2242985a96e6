#include "granular/analysis/Aggregate.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <tuple>

#include "granular/analysis/Statistic.hpp"
#include "granular/analysis/statistics/PackingScalars.hpp"

namespace granular::analysis {
namespace {

using Curve = FlatSample::Curve;

/// The numbers of a list (Missing ones NaN).
std::vector<double> listNumbers(const SampleField& list) {
  std::vector<double> out;
  out.reserve(list.items.size());
  for (const SampleField& item : list.items) out.push_back(item.value);
  return out;
}

/// Adds field, at dotted path, to out: a number (or a Missing one, NaN) is a scalar, an
/// object's members recurse, a list marked along() is a curve over its sibling list.
void flattenInto(const std::string& path, const SampleField& field, FlatSample& out) {
  using K = SampleField::Kind;
  if (field.kind == K::Number || field.kind == K::Missing) {
    out.scalars[path] = field.value;
    return;
  }
  if (field.kind != K::Object) return;
  for (const auto& [key, member] : field.members) {
    const std::string at = path.empty() ? key : path + "." + key;
    if (member.kind != K::List) {
      flattenInto(at, member, out);
      continue;
    }
    if (member.axis.empty()) continue;
    for (const auto& [xKey, x] : field.members) {
      if (xKey == member.axis && x.kind == K::List) {
        out.curves[at] = Curve{member.axis, listNumbers(x), listNumbers(member)};
      }
    }
  }
}

}  // namespace

FlatSample flattenSample(const schema::Statistics& s) {
  FlatSample out;
  flattenInto("packing", PackingScalarsStatistic::sample(s.packing), out);
  SampleField block = SampleField::object();
  for (const StatisticEntry* entry : statisticEntries()) entry->sample(s, block);
  flattenInto("", block, out);
  return out;
}

namespace {

/// Mean and standard error of values by the seed aggregation, NaN skipped.
schema::AggregatedScalar meanAndError(const std::vector<double>& values) {
  std::vector<SampleField> column;
  column.reserve(values.size());
  for (double v : values) column.push_back(SampleField::number(v));
  std::vector<const SampleField*> samples;
  for (const SampleField& f : column) samples.push_back(&f);
  const schema::AggregatedField field = aggregateFields(samples, MissingValues::Skip);
  schema::AggregatedScalar out;
  out.mean = field.mean;
  out.standardError = field.standardError.value_or(schema::kNotANumber);
  out.samples = field.samples;
  return out;
}

using Kind = SampleField::Kind;

/// Numbers of every sample at one field, or nullopt when one of them is not a number (under
/// Skip: when one is neither a number nor Missing; the Missing ones are left out).
std::optional<std::vector<double>> numbersOf(const std::vector<const SampleField*>& samples,
                                             MissingValues missing) {
  std::vector<double> x;
  x.reserve(samples.size());
  for (const SampleField* s : samples) {
    if (s->kind == Kind::Missing && missing == MissingValues::Skip) continue;
    if (s->kind != Kind::Number) return std::nullopt;
    x.push_back(s->value);
  }
  return x;
}

/// Mean (NaN when not finite) and standard error of x (absent for n < 2 or a non-finite mean).
std::pair<double, std::optional<double>> meanAndStandardError(const std::vector<double>& x) {
  double sum = 0.0;
  for (double v : x) sum += v;
  const double mean = sum / static_cast<double>(x.size());
  if (!std::isfinite(mean)) return {schema::kNotANumber, std::nullopt};
  if (x.size() < 2) return {mean, std::nullopt};
  return {mean, standardErrorOf(x, mean)};
}

/// The same text in every sample (or Missing in every sample): that field; else null.
schema::AggregatedField commonText(const std::vector<const SampleField*>& samples) {
  schema::AggregatedField out;
  const SampleField& first = *samples.front();
  for (const SampleField* s : samples) {
    if (s->kind != first.kind || (first.kind != Kind::Text && first.kind != Kind::Missing) ||
        s->text != first.text)
      return out;
  }
  if (first.kind == Kind::Text) {
    out.kind = schema::AggregatedField::Kind::Text;
    out.text = first.text;
  }
  return out;
}

}  // namespace

double standardErrorOf(const std::vector<double>& x, double mean) {
  const double n = static_cast<double>(x.size());
  double ss = 0.0;
  for (double v : x) ss += (v - mean) * (v - mean);
  return std::sqrt(ss / (n - 1.0)) / std::sqrt(n);
}

SampleField SampleField::number(double v) {
  SampleField out;
  if (std::isfinite(v)) {
    out.kind = Kind::Number;
    out.value = v;
  }
  return out;
}

SampleField SampleField::count(std::size_t v) { return number(static_cast<double>(v)); }

SampleField SampleField::flag(bool v) { return number(v ? 1.0 : 0.0); }

SampleField SampleField::textOf(std::string v) {
  SampleField out;
  out.kind = Kind::Text;
  out.text = std::move(v);
  return out;
}

SampleField SampleField::numbers(const std::vector<double>& v) {
  SampleField out;
  out.kind = Kind::List;
  out.items.reserve(v.size());
  for (double x : v) out.items.push_back(number(x));
  return out;
}

SampleField SampleField::counts(const std::vector<std::size_t>& v) {
  SampleField out;
  out.kind = Kind::List;
  out.items.reserve(v.size());
  for (std::size_t x : v) out.items.push_back(count(x));
  return out;
}

SampleField SampleField::object() {
  SampleField out;
  out.kind = Kind::Object;
  return out;
}

SampleField SampleField::along(std::string abscissa) && {
  axis = std::move(abscissa);
  return std::move(*this);
}

SampleField& SampleField::add(std::string key, SampleField field) {
  members.push_back({std::move(key), std::move(field)});
  return members.back().value;
}

schema::AggregatedField aggregateFields(const std::vector<const SampleField*>& samples,
                                        MissingValues missing) {
  using Out = schema::AggregatedField;
  Out out;
  if (samples.empty()) return out;
  const SampleField& first = *samples.front();
  if (const auto x = numbersOf(samples, missing)) {
    out.kind = Out::Kind::Scalar;
    out.samples = x->size();
    std::tie(out.mean, out.standardError) = meanAndStandardError(*x);
    return out;
  }
  const bool allObjects = std::all_of(samples.begin(), samples.end(),
                                      [](const SampleField* s) { return s->kind == Kind::Object; });
  if (allObjects) {
    out.kind = Out::Kind::Object;
    for (const SampleField::Member& member : first.members) {
      const std::string& key = member.key;  // a lambda may not capture a structured binding
      std::vector<const SampleField*> sub;
      for (const SampleField* s : samples) {
        const auto it = std::find_if(s->members.begin(), s->members.end(),
                                     [&](const auto& m) { return m.key == key; });
        if (it != s->members.end()) sub.push_back(&it->value);
      }
      if (sub.size() == samples.size()) out.members.push_back({key, aggregateFields(sub, missing)});
    }
    return out;
  }
  const bool allLists = std::all_of(samples.begin(), samples.end(), [&](const SampleField* s) {
    return s->kind == Kind::List && s->items.size() == first.items.size();
  });
  if (!allLists) return commonText(samples);
  const std::size_t length = first.items.size();
  std::vector<std::vector<const SampleField*>> columns(length);
  for (std::size_t k = 0; k < length; ++k) {
    for (const SampleField* s : samples) columns[k].push_back(&s->items[k]);
  }
  const bool allNumbers = std::all_of(columns.begin(), columns.end(), [&](const auto& c) {
    return numbersOf(c, missing).has_value();
  });
  if (allNumbers) {
    out.kind = Out::Kind::Series;
    out.samples = samples.size();
    for (const auto& column : columns) {
      const auto [mean, error] = meanAndStandardError(*numbersOf(column, missing));
      out.means.push_back(mean);
      out.standardErrors.push_back(error);
    }
    return out;
  }
  out.kind = Out::Kind::List;
  for (const auto& column : columns) out.items.push_back(aggregateFields(column, missing));
  return out;
}

schema::SeedAggregate aggregateSeeds(const std::vector<schema::Statistics>& samples) {
  schema::SeedAggregate out;
  if (samples.empty()) return out;
  // the statistics block lists the statistics by name
  std::map<std::string, const StatisticEntry*> byName;
  for (const StatisticEntry* entry : statisticEntries()) byName[entry->name] = entry;
  std::vector<SampleField> packings;
  std::vector<SampleField> blocks;
  for (const schema::Statistics& s : samples) {
    packings.push_back(PackingScalarsStatistic::sample(s.packing));
    SampleField block = SampleField::object();
    for (const auto& [name, entry] : byName) entry->sample(s, block);
    blocks.push_back(std::move(block));
  }
  std::vector<const SampleField*> p;
  std::vector<const SampleField*> b;
  for (const SampleField& f : packings) p.push_back(&f);
  for (const SampleField& f : blocks) b.push_back(&f);
  out.packing = aggregateFields(p);
  out.statistics = aggregateFields(b);
  return out;
}

double interpolateLinear(const std::vector<double>& x, const std::vector<double>& y, double xi) {
  if (x.empty() || x.size() != y.size()) return schema::kNotANumber;
  if (x.size() == 1) return xi == x.front() ? y.front() : schema::kNotANumber;
  const double tolerance = 1e-9 * std::max(1.0, std::abs(x.back() - x.front()));
  if (xi < x.front() - tolerance || xi > x.back() + tolerance) return schema::kNotANumber;
  auto it = std::upper_bound(x.begin(), x.end(), xi);
  if (it == x.begin()) return y.front();
  if (it == x.end()) return y.back();
  const auto k = static_cast<std::size_t>(it - x.begin());
  const double t = (xi - x[k - 1]) / (x[k] - x[k - 1]);
  return y[k - 1] + t * (y[k] - y[k - 1]);
}

schema::StatisticsAggregate aggregate(const std::vector<schema::Statistics>& samples) {
  schema::StatisticsAggregate out;
  out.samples = samples.size();
  std::vector<FlatSample> flat;
  flat.reserve(samples.size());
  for (const schema::Statistics& s : samples) flat.push_back(flattenSample(s));

  std::map<std::string, std::vector<double>> scalarValues;
  for (const FlatSample& f : flat) {
    for (const auto& [name, value] : f.scalars) scalarValues[name].push_back(value);
  }
  for (const auto& [name, values] : scalarValues) out.scalars[name] = meanAndError(values);

  std::map<std::string, std::vector<const Curve*>> curves;
  for (const FlatSample& f : flat) {
    for (const auto& [name, curve] : f.curves) curves[name].push_back(&curve);
  }
  for (const auto& [name, list] : curves) {
    // the common grid: the sample with the most points
    const Curve* grid = list.front();
    for (const Curve* c : list) {
      if (c->x.size() > grid->x.size()) grid = c;
    }
    schema::AggregatedCurve agg;
    agg.xName = grid->xName;
    agg.x = grid->x;
    for (std::size_t k = 0; k < grid->x.size(); ++k) {
      std::vector<double> values;
      for (const Curve* c : list) {
        values.push_back(c->x == grid->x ? c->y[k] : interpolateLinear(c->x, c->y, grid->x[k]));
      }
      const schema::AggregatedScalar point = meanAndError(values);
      agg.mean.push_back(point.mean);
      agg.standardError.push_back(point.standardError);
      agg.samples.push_back(point.samples);
    }
    out.curves[name] = std::move(agg);
  }
  return out;
}

schema::ParameterSweep sweep(
    const std::string& parameter,
    const std::vector<std::pair<double, std::vector<schema::Statistics>>>& groups) {
  std::vector<std::size_t> order(groups.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return groups[a].first < groups[b].first; });
  schema::ParameterSweep out;
  out.parameter = parameter;
  for (std::size_t k : order) {
    out.values.push_back(groups[k].first);
    out.aggregates.push_back(aggregate(groups[k].second));
  }
  return out;
}

}  // namespace granular::analysis
