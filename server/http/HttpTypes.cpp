#include "HttpTypes.hpp"

#include <boost/json.hpp>

#include "jobs/StudyPlanner.hpp"

namespace granular::server {

std::string HttpResponse::collectBody() const {
  if (!stream) return body;
  std::string all;
  std::string piece;
  for (bool more = true; more;) {
    piece.clear();
    more = stream(piece);
    all += piece;
  }
  return all;
}

HttpResponse errorResponse(int status, const std::string& code, const std::string& message,
                           const std::optional<std::string>& field) {
  boost::json::object error{{"code", code}, {"message", message}};
  if (field) error["field"] = *field;
  return jsonResponse(status, jsonText(boost::json::object{{"error", error}}));
}

HttpResponse jsonResponse(int status, std::string json) {
  HttpResponse r;
  r.status = status;
  r.body = std::move(json);
  return r;
}

}  // namespace granular::server
