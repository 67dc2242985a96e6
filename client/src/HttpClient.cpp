#include "granular/client/HttpClient.hpp"

#include <array>
#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "granular/client/ClientError.hpp"

namespace granular::client {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;
using boost::system::error_code;

namespace {

constexpr const char* kUserAgent = "granctl/0.1";
constexpr std::size_t kReadPiece = 64u << 10;

/// "Connection refused" → "connection refused".
std::string lowerFirst(std::string text) {
  if (!text.empty() && text[0] >= 'A' && text[0] <= 'Z') text[0] = static_cast<char>(text[0] + 32);
  return text;
}

/// Errors that mean a reused keep-alive connection was closed by the server while idle.
bool staleConnection(const error_code& ec) {
  return ec == http::error::end_of_stream || ec == asio::error::eof ||
         ec == asio::error::connection_reset || ec == asio::error::broken_pipe ||
         ec == asio::error::connection_aborted;
}

}  // namespace

/// The socket, its I/O context and the read buffer that outlives one message (keep-alive).
struct HttpClient::Connection {
  asio::io_context io;
  beast::tcp_stream stream{io};
  beast::flat_buffer buffer;
  bool open = false;
  int exchanges = 0;  ///< requests answered on this connection

  /// Runs one asynchronous operation to completion: a blocking call with a time limit.
  template <class Start>
  error_code run(Start&& start) {
    error_code result = asio::error::would_block;
    start([&result](error_code ec, auto&&...) { result = ec; });
    io.restart();
    io.run();
    return result;
  }

  void close() {
    error_code ignored;
    stream.socket().shutdown(tcp::socket::shutdown_both, ignored);
    stream.close();
    buffer.clear();
    open = false;
    exchanges = 0;
  }
};

HttpClient::HttpClient(ServerAddress server, std::string token, HttpTimeouts timeouts)
    : m_server(std::move(server)),
      m_token(std::move(token)),
      m_timeouts(timeouts),
      m_connection(std::make_unique<Connection>()) {}

HttpClient::~HttpClient() {
  if (m_connection && m_connection->open) m_connection->close();
}

HttpResult HttpClient::get(const std::string& target) {
  return exchange(Method::Get, target, {}, nullptr);
}

HttpResult HttpClient::del(const std::string& target) {
  return exchange(Method::Delete, target, {}, nullptr);
}

HttpResult HttpClient::post(const std::string& target, const std::string& jsonBody) {
  return exchange(Method::Post, target, jsonBody, nullptr);
}

HttpResult HttpClient::getStreamed(const std::string& target, const BodySink& sink) {
  return exchange(Method::Get, target, {}, &sink);
}

HttpResult HttpClient::exchange(Method method, const std::string& target, const std::string& body,
                                const BodySink* sink) {
  Connection& c = *m_connection;
  const std::string where = m_server.url;

  const bool post = method == Method::Post;
  const http::verb verb = post                       ? http::verb::post
                          : method == Method::Delete ? http::verb::delete_
                                                     : http::verb::get;
  http::request<http::string_body> request{verb, m_server.basePath + target, 11};
  request.set(http::field::host, m_server.hostHeader());
  request.set(http::field::user_agent, kUserAgent);
  request.keep_alive(true);
  if (!m_token.empty()) request.set(http::field::authorization, "Bearer " + m_token);
  if (post) {
    request.set(http::field::content_type, "application/json");
    request.body() = body;
  }
  request.prepare_payload();

  for (int attempt = 0;; ++attempt) {
    // connect (or reuse the open connection)
    if (!c.open) {
      tcp::resolver resolver(c.io);
      tcp::resolver::results_type endpoints;
      error_code ec = c.run([&](auto handler) {
        resolver.async_resolve(m_server.host, m_server.port,
                               [&endpoints, handler](error_code e, tcp::resolver::results_type r) {
                                 endpoints = std::move(r);
                                 handler(e);
                               });
      });
      if (ec) {
        throw NetworkError("cannot resolve " + m_server.host + " (from " + where +
                           "): " + lowerFirst(ec.message()));
      }
      c.stream.expires_after(m_timeouts.connect);
      ec = c.run([&](auto handler) { c.stream.async_connect(endpoints, handler); });
      if (ec) {
        c.stream.close();
        const std::string reason =
            ec == beast::error::timeout
                ? "no answer within " + std::to_string(m_timeouts.connect.count()) + " s"
                : lowerFirst(ec.message());
        throw NetworkError("cannot connect to " + where + ": " + reason +
                           " (is granulard running? set --server or GRANCTL_SERVER)");
      }
      c.open = true;
    }
    const bool reused = c.exchanges > 0;

    // send the request and read the response header
    c.stream.expires_after(m_timeouts.io);
    error_code ec = c.run([&](auto handler) { http::async_write(c.stream, request, handler); });
    http::response_parser<http::buffer_body> parser;
    parser.body_limit(boost::none);
    if (!ec) {
      c.stream.expires_after(m_timeouts.io);
      ec = c.run(
          [&](auto handler) { http::async_read_header(c.stream, c.buffer, parser, handler); });
    }
    if (ec) {
      c.close();
      if (reused && attempt == 0 && staleConnection(ec)) continue;  // idle keep-alive closed
      const std::string reason =
          ec == beast::error::timeout
              ? "no response within " + std::to_string(m_timeouts.io.count()) + " s"
              : lowerFirst(ec.message());
      throw NetworkError("request to " + where + " failed: " + reason);
    }

    HttpResult result;
    result.status = static_cast<int>(parser.get().result_int());
    result.contentType = std::string(parser.get()[http::field::content_type]);
    const bool toSink = sink != nullptr && result.ok();

    // read the body piece by piece
    std::array<char, kReadPiece> piece{};
    while (!parser.is_done()) {
      parser.get().body().data = piece.data();
      parser.get().body().size = piece.size();
      c.stream.expires_after(m_timeouts.io);
      ec = c.run([&](auto handler) { http::async_read(c.stream, c.buffer, parser, handler); });
      if (ec == http::error::need_buffer) ec = {};
      if (ec) {
        c.close();
        const std::string reason =
            ec == beast::error::timeout
                ? "the server stalled for " + std::to_string(m_timeouts.io.count()) + " s"
                : lowerFirst(ec.message());
        throw NetworkError("reading the response from " + where + " failed: " + reason);
      }
      const std::size_t n = piece.size() - parser.get().body().size;
      if (n == 0) continue;
      if (toSink) {
        (*sink)(std::string_view(piece.data(), n));
      } else {
        if (result.body.size() + n > kMaxBodyBytes) {
          c.close();
          throw failure("the response from " + where + " is larger than " +
                        std::to_string(kMaxBodyBytes >> 20) + " MiB");
        }
        result.body.append(piece.data(), n);
      }
    }
    ++c.exchanges;
    if (!parser.keep_alive()) c.close();
    return result;
  }
}

std::string percentEncode(std::string_view text) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out;
  out.reserve(text.size() * 3);
  for (const char ch : text) {
    const auto u = static_cast<unsigned char>(ch);
    const bool unreserved = (u >= 'A' && u <= 'Z') || (u >= 'a' && u <= 'z') ||
                            (u >= '0' && u <= '9') || u == '-' || u == '.' || u == '_' || u == '~';
    if (unreserved) {
      out += ch;
    } else {
      out += '%';
      out += kHex[u >> 4];
      out += kHex[u & 15];
    }
  }
  return out;
}

}  // namespace granular::client
