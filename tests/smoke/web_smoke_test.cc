// The web layer runs a real civetweb server on 127.0.0.1 and answers HTTP.
#include <civetweb.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "engine/core/version.h"
#include "web/server/http_server.h"

namespace cairn::web {
namespace {

struct Response {
  int status = 0;
  std::string body;
};

// A real HTTP client over TCP (civetweb's client API), no mock.
Response Get(int port, const std::string& path) {
  char error[256] = "";
  mg_connection* connection = mg_connect_client("127.0.0.1", port, 0, error, sizeof error);
  if (connection == nullptr) {
    ADD_FAILURE() << "cannot connect to 127.0.0.1:" << port << ": " << error;
    return {};
  }
  mg_printf(connection, "GET %s HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n",
            path.c_str());
  Response response;
  if (mg_get_response(connection, error, sizeof error, 5000) < 0) {
    ADD_FAILURE() << "no response to GET " << path << ": " << error;
    mg_close_connection(connection);
    return {};
  }
  response.status = mg_get_response_info(connection)->status_code;
  char buffer[4096];
  int read = 0;
  while ((read = mg_read(connection, buffer, sizeof buffer)) > 0)
    response.body.append(buffer, read);
  mg_close_connection(connection);
  return response;
}

TEST(WebSmoke, HealthzAnswersJsonOnAFreeLoopbackPort) {
  Server server;  // port 0: the OS picks a free one
  ASSERT_GT(server.port(), 0);
  const Response response = Get(server.port(), "/healthz");
  ASSERT_EQ(response.status, 200) << response.body;
  const auto json = nlohmann::json::parse(response.body);
  EXPECT_EQ(json.at("status"), "ok");
  EXPECT_EQ(json.at("version"), Version());
}

TEST(WebSmoke, UnknownRouteIs404WithJsonError) {
  Server server;
  const Response response = Get(server.port(), "/no/such/thing");
  EXPECT_EQ(response.status, 404);
  EXPECT_EQ(nlohmann::json::parse(response.body).at("error"), "no such route: /no/such/thing");
}

TEST(WebSmoke, TakenPortIsAClearError) {
  Server first;
  ServerOptions options;
  options.port = first.port();
  try {
    Server second(options);
    FAIL() << "a second server bound the same port";
  } catch (const std::exception& error) {
    EXPECT_EQ(std::string(error.what()),
              "web server: cannot listen on 127.0.0.1:" + std::to_string(first.port()) +
                  " (address in use or not available)");
  }
}

}  // namespace
}  // namespace cairn::web
