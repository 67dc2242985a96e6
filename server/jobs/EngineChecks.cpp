#include "EngineChecks.hpp"

#include "granular/schema/AtomicFile.hpp"

#include <stdlib.h>

#include <boost/json.hpp>
#include <fstream>
#include <stdexcept>

#include "executors/Command.hpp"
#include "granular/schema/SpeedAccuracyJson.hpp"

namespace granular::server {

namespace fs = std::filesystem;
namespace json = boost::json;

namespace {

/// A directory only this process can write (mkdtemp, mode 0700), removed with its contents.
class PrivateDirectory {
 public:
  PrivateDirectory() {
    std::string pattern = (fs::temp_directory_path() / "granulard-check-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) {
      throw std::runtime_error("cannot create a private directory for the engine's checks");
    }
    m_path = pattern;
  }
  ~PrivateDirectory() {
    std::error_code ignored;
    fs::remove_all(m_path, ignored);
  }
  PrivateDirectory(const PrivateDirectory&) = delete;
  PrivateDirectory& operator=(const PrivateDirectory&) = delete;
  const fs::path& path() const { return m_path; }

 private:
  fs::path m_path;
};

json::value requestJson(const std::vector<EngineJobCheck>& jobs,
                        const std::optional<CollisionTimeRequest>& collisionTimes) {
  json::array list;
  for (const EngineJobCheck& job : jobs) {
    list.push_back(json::object{{"params", job.params},
                                {"allow_unstable_dt", job.allowUnstableDt},
                                {"lammps", job.lammps}});
  }
  json::object request{{"jobs", list}};
  if (collisionTimes) {
    json::array factors;
    for (double f : collisionTimes->knFactors) factors.push_back(schema::exactNumber(f));
    request["collision_times"] =
        json::object{{"law", schema::contactLawName(collisionTimes->law)},
                     {"kn", schema::exactNumber(collisionTimes->kn)},
                     {"kt", schema::exactNumber(collisionTimes->kt)},
                     {"gamma_n", schema::exactNumber(collisionTimes->gammaN)},
                     {"kn_factors", factors}};
  }
  return request;
}

EngineCheckAnswer answerFrom(const std::string& out, std::size_t jobs) {
  boost::system::error_code ec;
  const json::value answer = json::parse(out, ec);
  if (ec || !answer.is_object()) throw std::runtime_error("the worker's check answer is not JSON");
  const json::object& o = answer.get_object();
  const json::value* verdicts = o.if_contains("jobs");
  if (verdicts == nullptr || !verdicts->is_array() || verdicts->get_array().size() != jobs) {
    throw std::runtime_error("the worker's check answer has no verdict per job");
  }
  EngineCheckAnswer result;
  for (const json::value& v : verdicts->get_array()) {
    if (v.is_null()) {
      result.refusals.emplace_back(std::nullopt);
      continue;
    }
    const json::value* field = v.is_object() ? v.get_object().if_contains("field") : nullptr;
    const json::value* message = v.is_object() ? v.get_object().if_contains("message") : nullptr;
    if (field == nullptr || !field->is_string() || message == nullptr || !message->is_string()) {
      throw std::runtime_error("the worker's check answer has a malformed refusal");
    }
    result.refusals.emplace_back(
        schema::ConfigError(std::string(field->get_string()), std::string(message->get_string())));
  }
  if (const json::value* times = o.if_contains("collision_times"); times && times->is_object()) {
    const json::object& t = times->get_object();
    try {
      result.collisionTime = schema::exactNumberFrom(t.at("base"), "collision_times.base");
      for (const json::value& soft : t.at("kn").as_array()) {
        result.softenedCollisionTimes.push_back(
            schema::exactNumberFrom(soft, "collision_times.kn[]"));
      }
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string("the worker's collision times: ") + e.what());
    }
  }
  return result;
}

}  // namespace

EngineCheckAnswer askEngine(const fs::path& worker, const std::vector<EngineJobCheck>& jobs,
                            const std::optional<CollisionTimeRequest>& collisionTimes) {
  if (worker.empty()) throw std::runtime_error("no worker is configured for the engine's checks");
  const PrivateDirectory dir;
  const fs::path request = dir.path() / "request.json";
  schema::writeFileAtomically(request, json::serialize(requestJson(jobs, collisionTimes)));
  const CommandResult run =
      runCommand({worker.string(), "check", request.string()}, {}, kEngineCheckTimeoutSeconds);
  if (!run.ok()) throw std::runtime_error("granular-worker check: " + run.describe());
  EngineCheckAnswer answer = answerFrom(run.out, jobs.size());
  if (collisionTimes && answer.collisionTime &&
      answer.softenedCollisionTimes.size() != collisionTimes->knFactors.size()) {
    throw std::runtime_error("the worker's check answer has no collision time per kn factor");
  }
  return answer;
}

}  // namespace granular::server
