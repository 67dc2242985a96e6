// The JSON mapping of force_profile: {"z", "f_mean", "f_stderr", "counts", "slab_width",
// "mean_force"}.

#include "granular/schema/StatisticJson.hpp"
#include "granular/schema/statistics/ForceProfile.hpp"

namespace granular::schema {

const StatisticJsonEntry& forceProfileJson() {
  using namespace json_fields;
  namespace json = boost::json;
  static const StatisticJsonEntry entry{
      kForceProfileName,
      [](const Statistics& s, json::object& block) {
        const std::optional<ForceProfile>& p = forceProfileIn(s);
        if (!p) return;
        block[kForceProfileName] = json::object{{"z", numbers(p->z)},
                                                {"f_mean", numbers(p->fMean)},
                                                {"f_stderr", numbers(p->fStderr)},
                                                {"counts", counts(p->counts)},
                                                {"slab_width", number(p->slabWidth)},
                                                {"mean_force", number(p->meanForce)}};
      },
      [](const json::object& block, Statistics& s) {
        const json::value* v = block.if_contains(kForceProfileName);
        if (!v) return;
        const std::string w = std::string("statistics.") + kForceProfileName;
        const json::object& o = objectAt(*v, w);
        ForceProfile p;
        p.z = numbersAt(o, "z", w);
        p.fMean = numbersAt(o, "f_mean", w);
        p.fStderr = numbersAt(o, "f_stderr", w);
        p.counts = countsAt(o, "counts", w);
        if (p.fMean.size() != p.z.size()) badField(w + ".f_mean", "must have the length of z");
        p.slabWidth = numberOr(o, "slab_width", w, 0.0);
        p.meanForce = numberOr(o, "mean_force", w);
        forceProfileIn(s) = std::move(p);
      }};
  return entry;
}

}  // namespace granular::schema
