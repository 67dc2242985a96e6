#include "HttpServer.hpp"

#include <boost/asio.hpp>
#include <boost/asio/experimental/as_tuple.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/url/parse.hpp>
#include <chrono>
#include <thread>
#include <vector>

#include "BeastRequest.hpp"
#include "common/Log.hpp"

namespace granular::server {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using asio::ip::tcp;
using Clock = std::chrono::steady_clock;

namespace {

constexpr auto kWriteTimeout = std::chrono::seconds(60);
constexpr auto kTuple = asio::experimental::as_tuple(asio::use_awaitable);

}  // namespace

bool toRequest(const http::request<http::string_body>& in, HttpRequest& out) {
  out.method = std::string(in.method_string());
  const auto target = boost::urls::parse_origin_form(in.target());
  if (!target) return false;
  out.path = std::string(target->path());
  for (const auto& param : target->params()) out.query[param.key] = param.value;
  out.body = in.body();
  if (const auto it = in.find(http::field::authorization); it != in.end()) {
    out.authorization = std::string(it->value());
  }
  if (const auto it = in.find(http::field::host); it != in.end()) {
    out.host = std::string(it->value());
  }
  if (const auto it = in.find(http::field::origin); it != in.end()) {
    out.origin = std::string(it->value());
  }
  return true;
}

bool isLoopbackHost(const std::string& host) {
  if (host == "localhost") return true;
  boost::system::error_code ec;
  const auto address = asio::ip::make_address(host, ec);
  return !ec && address.is_loopback();
}

struct HttpServer::Impl {
  const Api& api;
  Metrics& metrics;
  HttpServerConfig config;
  asio::io_context io;
  tcp::acceptor acceptor{io};
  asio::signal_set signals{io, SIGINT, SIGTERM};
  int signalNumber = 0;

  Impl(const Api& a, Metrics& m, HttpServerConfig c) : api(a), metrics(m), config(c) {}

  asio::awaitable<void> send(beast::tcp_stream& stream, const HttpResponse& response,
                             unsigned version, bool keepAlive, boost::system::error_code& ec) {
    if (!response.stream) {
      http::response<http::string_body> out{static_cast<http::status>(response.status), version};
      out.set(http::field::server, "granulard");
      out.set(http::field::content_type, response.contentType);
      for (const auto& [name, value] : response.headers) out.set(name, value);
      out.keep_alive(keepAlive);
      out.body() = response.body;
      out.prepare_payload();
      stream.expires_after(kWriteTimeout);
      std::tie(ec, std::ignore) = co_await http::async_write(stream, out, kTuple);
      co_return;
    }
    http::response<http::empty_body> head{static_cast<http::status>(response.status), version};
    head.set(http::field::server, "granulard");
    head.set(http::field::content_type, response.contentType);
    for (const auto& [name, value] : response.headers) head.set(name, value);
    head.keep_alive(keepAlive);
    head.chunked(true);
    http::response_serializer<http::empty_body> serializer{head};
    stream.expires_after(kWriteTimeout);
    std::tie(ec, std::ignore) = co_await http::async_write_header(stream, serializer, kTuple);
    if (ec) co_return;
    std::string piece;
    for (bool more = true; more;) {
      piece.clear();
      more = response.stream(piece);  // throws only on a store error: the connection is dropped
      if (piece.empty()) continue;
      stream.expires_after(kWriteTimeout);
      std::tie(ec, std::ignore) =
          co_await asio::async_write(stream, http::make_chunk(asio::buffer(piece)), kTuple);
      if (ec) co_return;
    }
    std::tie(ec, std::ignore) = co_await asio::async_write(stream, http::make_chunk_last(), kTuple);
  }

  asio::awaitable<void> session(tcp::socket socket) {
    beast::tcp_stream stream(std::move(socket));
    beast::flat_buffer buffer;
    try {
      for (;;) {
        http::request_parser<http::string_body> parser;
        parser.body_limit(config.maxBodyBytes);
        parser.header_limit(static_cast<std::uint32_t>(config.maxHeaderBytes));
        stream.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(config.idleTimeoutSeconds)));
        auto [readError, bytesRead] = co_await http::async_read(stream, buffer, parser, kTuple);
        const auto start = Clock::now();
        boost::system::error_code ec;
        static_cast<void>(bytesRead);
        if (readError) {
          if (readError == http::error::end_of_stream || readError == beast::error::timeout ||
              readError == asio::error::eof || readError == asio::error::connection_reset ||
              readError == asio::error::operation_aborted) {
            break;
          }
          HttpResponse error =
              readError == http::error::body_limit
                  ? errorResponse(413, "body_too_large",
                                  "the request body exceeds " +
                                      std::to_string(config.maxBodyBytes) + " bytes")
              : readError == http::error::header_limit
                  ? errorResponse(431, "header_too_large", "the request header is too large")
                  : errorResponse(400, "malformed_request", "the request is not valid HTTP/1.1");
          co_await send(stream, error, 11, false, ec);
          metrics.recordRequest("?", "malformed", error.status,
                                std::chrono::duration<double>(Clock::now() - start).count());
          break;
        }
        const auto& message = parser.get();
        HttpRequest request;
        HttpResponse response;
        std::string route = "malformed";
        if (!toRequest(message, request)) {
          response = errorResponse(400, "malformed_request", "the request target is not valid");
        } else {
          response = api.handle(request, route);
        }
        const bool keepAlive = message.keep_alive();
        co_await send(stream, response, message.version(), keepAlive, ec);
        metrics.recordRequest(request.method.empty() ? "?" : request.method, route, response.status,
                              std::chrono::duration<double>(Clock::now() - start).count());
        if (ec || !keepAlive) break;
      }
    } catch (const std::exception& e) {
      logLine(std::string("connection dropped: ") + e.what());
    }
    boost::system::error_code ignored;
    stream.socket().shutdown(tcp::socket::shutdown_send, ignored);
  }

  asio::awaitable<void> acceptLoop() {
    for (;;) {
      auto [ec, socket] = co_await acceptor.async_accept(kTuple);
      if (ec) {
        if (ec == asio::error::operation_aborted || !acceptor.is_open()) co_return;
        continue;
      }
      socket.set_option(tcp::no_delay(true), ec);
      asio::co_spawn(acceptor.get_executor(), session(std::move(socket)), asio::detached);
    }
  }
};

HttpServer::HttpServer(const Api& api, Metrics& metrics, HttpServerConfig config)
    : m_impl(std::make_unique<Impl>(api, metrics, config)) {}

HttpServer::~HttpServer() = default;

std::error_code HttpServer::listen(const std::string& host, std::uint16_t port,
                                   std::string& bound) {
  boost::system::error_code ec;
  tcp::resolver resolver(m_impl->io);
  const auto results = resolver.resolve(host, std::to_string(port), ec);
  if (ec) return ec;
  if (results.empty()) return std::make_error_code(std::errc::address_not_available);
  const tcp::endpoint endpoint = results.begin()->endpoint();
  auto& acceptor = m_impl->acceptor;
  acceptor.open(endpoint.protocol(), ec);
  if (ec) return ec;
  acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  acceptor.bind(endpoint, ec);
  if (ec) return ec;
  acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) return ec;
  ::fcntl(acceptor.native_handle(), F_SETFD, FD_CLOEXEC);
  const auto local = acceptor.local_endpoint(ec);
  if (ec) return ec;
  const std::string address = local.address().to_string();
  bound = (local.address().is_v6() ? "[" + address + "]" : address) + ":" +
          std::to_string(local.port());
  return {};
}

int HttpServer::run() {
  Impl& impl = *m_impl;
  impl.signals.async_wait([&impl](const boost::system::error_code& ec, int number) {
    if (ec) return;
    impl.signalNumber = number;
    boost::system::error_code ignored;
    impl.acceptor.close(ignored);
    impl.io.stop();
  });
  asio::co_spawn(impl.io, impl.acceptLoop(), asio::detached);
  std::vector<std::thread> threads;
  for (int k = 1; k < std::max(1, impl.config.threads); ++k) {
    threads.emplace_back([&impl] { impl.io.run(); });
  }
  impl.io.run();
  for (auto& t : threads) t.join();
  return impl.signalNumber;
}

void HttpServer::stop() {
  asio::post(m_impl->io, [this] {
    boost::system::error_code ignored;
    m_impl->acceptor.close(ignored);
    m_impl->io.stop();
  });
}

}  // namespace granular::server
