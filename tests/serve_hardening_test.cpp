// One message must never take the live host down: the hostile inputs of the black-box
// campaign (docs/reliability.md) sent to a real server on 127.0.0.1, each answered with an
// error naming its field while the server goes on; the same value refused in the same words
// at every door; bounded queries, URDFs and files; the inbound queue, static files, the
// token and /health; SIGTERM while the engine is stuck.
#include <catch2/catch.hpp>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "protocol.hpp"
#include "serve_client.hpp"
#include "server.hpp"
#include "test_support.hpp"
#include "vantage/bounds.hpp"
#include "vantage/knowledge.hpp"
#include "vantage/scenario.hpp"

using namespace vantage;
using vantage::testing::httpGet;
using vantage::testing::Json;
using vantage::testing::WsClient;
namespace fs = std::filesystem;

namespace {

const fs::path kMessages = fs::path(VANTAGE_TEST_DATA_DIR) / "hardening" / "messages";
const fs::path kUrdfs = fs::path(VANTAGE_TEST_DATA_DIR) / "hardening" / "urdf";

serve::ServeOptions loopback() {
  serve::ServeOptions o;
  o.bind = "127.0.0.1";
  o.port = 0;
  o.log = [](const std::string&) {};
  o.base_dir = kMessages.string();
  return o;
}

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("vantage-hardening-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The server is alive and its scene unchanged: a ping answered, the table still the one entity.
void expectAlive(WsClient& c, const std::string& after) {
  INFO("after " << after);
  const Json pong = c.request({{"op", "ping"}}, "alive");
  REQUIRE(pong["op"] == "pong");
  const Json scene = c.request({{"op", "scene"}}, "scene");
  REQUIRE(scene["entities"].size() == 1);
  CHECK(scene["entities"][0]["id"] == "TABLE");
}

void addTable(WsClient& c) {
  const Json r = c.request(Json::parse(R"({"op":"update","time":0,"add":[{"id":"TABLE","shape":{"box":[1.2,0.8,0.05]},
      "transform":{"translation":{"x":0,"y":0,"z":0.725}},"movable":false}]})"),
                           "table");
  REQUIRE(r["op"] == "updated");
}

}  // namespace

TEST_CASE("every hostile message of the campaign gets an error naming its field, and the server lives on",
          "[serve][hardening]") {
  serve::Server server(loopback(), vantage::testing::realPlugins());
  server.start();
  WsClient c(server.port());
  REQUIRE(c.receive()->at("op") == "welcome");
  addTable(c);

  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(kMessages)) files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  REQUIRE(files.size() >= 17);
  for (const auto& file : files) {
    INFO(file.filename().string());
    c.sendText(readFile(file));
    const auto answer = c.receive(std::chrono::seconds(30));
    REQUIRE(answer);
    CHECK((*answer)["op"] == "error");
    CHECK((*answer)["code"] != "internal");
    CHECK(!(*answer)["message"].get<std::string>().empty());
    // Every refusal names what it refuses, except a message that is not JSON at all.
    if ((*answer)["code"] != "bad_json" || file.filename() == "duplicate_op.json") CHECK(answer->contains("field"));
    expectAlive(c, file.filename().string());
  }

  // Messages too large to commit: generated here.
  SECTION("queries of 12,000 and 100,000 patterns are refused at once, not joined") {
    for (const int patterns : {12000, 100000}) {
      std::string query;
      for (int i = 0; i < patterns; ++i) query += (i ? ", " : "") + std::string("?x") + std::to_string(i) + " isOn ?y";
      const auto started = std::chrono::steady_clock::now();
      const Json r = c.request({{"op", "query"}, {"query", query}}, "q" + std::to_string(patterns));
      CHECK(r["op"] == "error");
      CHECK(r["field"] == "query");
      CHECK_THAT(r["message"].get<std::string>(), Catch::Contains("bytes; at most 65536 are read"));
      CHECK(std::chrono::steady_clock::now() - started < std::chrono::seconds(5));  // not a timing claim: no join at all
      expectAlive(c, std::to_string(patterns) + " patterns");
    }
  }
  SECTION("a URDF of 100,000 nested elements and a 2 GiB URDF are refused, not parsed") {
    const fs::path nested = scratch("nested.urdf");
    {
      std::ofstream out(nested);
      out << "<robot name=\"deep\"><link name=\"base\"/>";
      for (int i = 0; i < 100000; ++i) out << "<a>";
      for (int i = 0; i < 100000; ++i) out << "</a>";
      out << "</robot>\n";
    }
    const Json deep = c.request({{"op", "update"}, {"add", {{{"id", "DEEP"}, {"kind", "robot"}, {"urdf", nested.string()}}}}}, "deep");
    CHECK(deep["op"] == "error");
    CHECK(deep["field"] == "add[0].urdf");
    CHECK_THAT(deep["message"].get<std::string>(), Catch::Contains("nest deeper than 32 levels"));
    const fs::path huge = scratch("huge.urdf");
    { std::ofstream(huge) << "<robot name=\"huge\">"; }
    fs::resize_file(huge, std::uintmax_t{2} << 30);  // sparse: no 2 GiB written
    const Json big = c.request({{"op", "update"}, {"add", {{{"id", "HUGE"}, {"kind", "robot"}, {"urdf", huge.string()}}}}}, "huge");
    CHECK(big["op"] == "error");
    CHECK_THAT(big["message"].get<std::string>(), Catch::Contains("2048 MiB, more than the 16 MiB a URDF may be"));
    expectAlive(c, "the URDFs");
    fs::remove(nested);
    fs::remove(huge);
  }
}

TEST_CASE("a URDF's graph errors name the joint and its line, and its size, nesting and attributes are bounded",
          "[hardening][urdf]") {
  const std::tuple<const char*, int, const char*> cases[] = {
      {"cycle_through_root.urdf", 8, "joint 'back_to_base' closes a cycle of joints through link"},
      {"two_parents.urdf", 8, "link 'hand' has two parents: joint 'left_to_hand' and joint 'to_hand' (line 7)"},
      {"missing_child.urdf", 4, "joint 'to_gripper': its child link 'gripper' is not declared"},
      {"detached_cycle.urdf", 9, "closes a cycle of joints through link 'ring_a' (detached from the root link 'base')"},
  };
  for (const auto& [file, line, words] : cases) {
    INFO(file);
    AgentSpec robot;
    robot.id = "R";
    robot.kind = EntityKind::Robot;
    robot.urdf = (kUrdfs / file).string();
    Engine e;
    try {
      e.addAgent(robot);
      FAIL("accepted");
    } catch (const InputError& err) {
      CHECK(err.file() == robot.urdf);
      CHECK(err.line() == line);
      CHECK_THAT(err.what(), Catch::Contains(words));
    }
  }
  auto refusal = [](const std::string& text) -> std::string {
    const fs::path file = scratch("generated.urdf");
    std::ofstream(file) << text;
    AgentSpec robot;
    robot.id = "R";
    robot.kind = EntityKind::Robot;
    robot.urdf = file.string();
    Engine e;
    try {
      e.addAgent(robot);
    } catch (const InputError& err) {
      return err.what();
    }
    return "";
  };
  std::string attributes = "<robot name=\"r\"";
  for (int i = 0; i < 100000; ++i) attributes += " a" + std::to_string(i) + "=\"1\"";
  const auto started = std::chrono::steady_clock::now();
  CHECK_THAT(refusal(attributes + "><link name=\"l\"/></robot>"), Catch::Contains("more than 64 attributes"));
  CHECK(std::chrono::steady_clock::now() - started < std::chrono::seconds(5));
  CHECK_THAT(refusal("<robot name=\"r\"><link name=\"l\" name=\"m\"/></robot>"), Catch::Contains("the attribute 'name' twice"));
  // Not a URDF: refused without quoting it (it may be any file on the host).
  const std::string secret = refusal("root:$y$SECRETHASH:19000:0:99999:7:::\n");
  CHECK_THAT(secret, Catch::Contains("no <robot> element"));
  CHECK_THAT(secret, !Catch::Contains("SECRET"));
  // A FIFO is not read (it would block).
  const fs::path fifo = scratch("robot.fifo");
  fs::remove(fifo);
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  AgentSpec robot;
  robot.id = "R";
  robot.kind = EntityKind::Robot;
  robot.urdf = fifo.string();
  Engine e;
  CHECK_THROWS_WITH(e.addAgent(robot), Catch::Contains("not a regular file"));
  fs::remove(fifo);
}

TEST_CASE("a deployment or scenario that is no Vantage file, or a FIFO, is refused without quoting it", "[hardening][config]") {
  const fs::path shadow = scratch("shadow");
  std::ofstream(shadow) << "root:$y$j9T$SECRETHASH:19000:0:99999:7:::\ndaemon:*:19000:0:99999:7:::\n";
  for (auto load : {+[](const std::string& p) { loadDeployment(p); }, +[](const std::string& p) { loadScenario(p); }}) {
    try {
      load(shadow.string());
      FAIL("accepted");
    } catch (const InputError& e) {
      CHECK_THAT(e.what(), Catch::Contains("is not a"));
      CHECK_THAT(e.what(), !Catch::Contains("SECRET") && !Catch::Contains("daemon"));
    }
  }
  const fs::path keys = scratch("keys.yaml");
  std::ofstream(keys) << "password: SECRETVALUE\ntoken: abc\n";
  CHECK_THROWS_WITH(loadDeployment(keys.string()), !Catch::Contains("SECRETVALUE") && !Catch::Contains("password"));
  const fs::path fifo = scratch("deploy.fifo");
  fs::remove(fifo);
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  CHECK_THROWS_WITH(loadDeployment(fifo.string()), Catch::Contains("is not a regular file"));
  fs::remove(fifo);
}

TEST_CASE("queries are bounded in size and joined without recursion", "[hardening][query]") {
  std::string many;
  for (int i = 0; i < 65; ++i) many += (i ? ", " : "") + std::string("?a isOn ?b");
  CHECK_THROWS_WITH(parseQuery(many), Catch::Contains("65 patterns; at most 64"));
  std::string variables;
  for (int i = 0; i < 33; ++i) variables += (i ? ", " : "") + std::string("?a") + std::to_string(i) + " isOn ?b" + std::to_string(i);
  CHECK_THROWS_WITH(parseQuery(variables), Catch::Contains("66 variables; at most 64"));
  CHECK_THROWS_WITH(parseQuery(std::string(70000, ' ') + "?a isOn ?b"), Catch::Contains("at most 65536 are read"));

  // A chain of 1,500 patterns over a chain of 1,500 facts, joined on a thread with a 64 KiB
  // stack: one answer. A join that recursed once per pattern would overflow that stack.
  constexpr int kLength = 1500;
  std::vector<FactRecord> facts;
  Query chain;
  for (int i = 0; i < kLength; ++i) {
    FactRecord f;
    f.model = "M";
    f.subject = "N" + std::to_string(i);
    f.predicate = "next" + std::to_string(i);  // one candidate a pattern: the depth, not the breadth, is tested
    f.object = "N" + std::to_string(i + 1);
    facts.push_back(f);
    chain.push_back({"?v" + std::to_string(i), f.predicate, "?v" + std::to_string(i + 1)});
  }
  std::vector<QueryAnswer> answers;
  std::string error;
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, 64 * 1024);
  struct Job {
    const Query* query;
    const std::vector<FactRecord>* facts;
    std::vector<QueryAnswer>* answers;
    std::string* error;
  } job{&chain, &facts, &answers, &error};
  pthread_t thread;
  REQUIRE(pthread_create(&thread, &attr, +[](void* arg) -> void* {
    auto* j = static_cast<Job*>(arg);
    try {
      *j->answers = matchQuery(*j->query, "M", *j->facts, QueryLimits{});
    } catch (const std::exception& e) {
      *j->error = e.what();
    }
    return nullptr;
  }, &job) == 0);
  pthread_join(thread, nullptr);
  pthread_attr_destroy(&attr);
  INFO(error);
  CHECK(error.empty());
  REQUIRE(answers.size() == 1);
  CHECK(answers[0].bindings.at("?v0") == "N0");
  CHECK(answers[0].bindings.at("?v1500") == "N1500");
}

TEST_CASE("strict JSON: a key given twice is refused with its path, deep nesting too", "[hardening][protocol]") {
  try {
    serve::parseMessage(R"({"op":"ping","op":"update"})");
    FAIL("accepted");
  } catch (const UsageError& e) {
    CHECK(e.field() == "op");
    CHECK_THAT(e.message(), Catch::Contains("the key 'op' is given twice"));
  }
  try {
    serve::parseMessage(R"({"op":"update","add":[{"id":"A"},{"id":"B","shape":{"box":[1,1,1],"box":[2,2,2]}}]})");
    FAIL("accepted");
  } catch (const UsageError& e) {
    CHECK(e.field() == "add[1].shape.box");
  }
  CHECK_THROWS_WITH(serve::parseMessage(std::string(100, '[') + std::string(100, ']')), Catch::Contains("deeper than 64"));
  CHECK(serve::parseMessage(R"({"a":{"k":1},"b":{"k":2},"c":[{"k":1},{"k":1}]})").size() == 3);  // same key, other objects
  CHECK_THROWS_AS(serve::parseMessage("{"), std::invalid_argument);
  // A number beyond a double is malformed JSON (the same answer as any other), never another exception.
  CHECK_THROWS_AS(serve::parseMessage(R"({"op":"update","agents":{"GIANT":{"joints":{"j":2e308}}}})"), std::invalid_argument);
  CHECK_THROWS_WITH(serve::parseMessage(R"({"x":-2e308})"), Catch::Contains("2e308"));
}

TEST_CASE("resume_from, the token's scheme and its comparison, /health without the token", "[serve][hardening]") {
  serve::ServeOptions o = loopback();
  o.token = "s3cret";
  o.journal = scratch("health.db").string();
  fs::remove(o.journal);
  serve::Server server(o, vantage::testing::realPlugins());
  server.start();
  for (const char* target : {"/?token=s3cret&resume_from=-1", "/?token=s3cret&resume_from=18446744073709551616",
                             "/?token=s3cret&resume_from=+3", "/?token=s3cret&resume_from=0x10"}) {
    INFO(target);
    WsClient::Options opts;
    opts.target = target;
    WsClient refused(server.port(), opts);
    CHECK(refused.refusedStatus() == 400);
  }
  for (const char* scheme : {"Bearer s3cret", "bearer s3cret", "BEARER  s3cret"}) {
    INFO(scheme);
    WsClient::Options opts;
    opts.authorization = scheme;
    WsClient ok(server.port(), opts);
    CHECK(ok.open());
  }
  for (const char* wrong : {"Bearer s3cre", "Bearer s3cret!", "Bearer S3CRET", "Basic s3cret"}) {
    WsClient::Options opts;
    opts.authorization = wrong;
    WsClient no(server.port(), opts);
    CHECK(no.refusedStatus() == 401);
  }
  const auto [status, body] = httpGet(server.port(), "/health");
  REQUIRE(status == 200);
  const Json health = Json::parse(body);
  CHECK(health["journal"] == true);
  CHECK(!health.contains("journal_path"));
  CHECK(body.find(fs::temp_directory_path().string()) == std::string::npos);
  const auto [trusted_status, trusted_body] = httpGet(server.port(), "/health", "Bearer s3cret");
  REQUIRE(trusted_status == 200);
  CHECK(Json::parse(trusted_body)["journal_path"] == o.journal);
  server.stop();
  fs::remove(o.journal);
}

TEST_CASE("static files: a large one is refused, a FIFO is not served, a file is sent whole in chunks", "[serve][hardening]") {
  const fs::path root = scratch("web");
  fs::create_directories(root);
  { std::ofstream(root / "big.bin") << "x"; }
  fs::resize_file(root / "big.bin", std::uintmax_t{2} << 30);
  std::string content(3u << 20, '\0');
  for (std::size_t i = 0; i < content.size(); ++i) content[i] = static_cast<char>('a' + i % 26);
  std::ofstream(root / "page.js", std::ios::binary) << content;
  fs::remove(root / "pipe");
  REQUIRE(::mkfifo((root / "pipe").c_str(), 0600) == 0);
  serve::ServeOptions o = loopback();
  o.web_root = root.string();
  serve::Server server(o, vantage::testing::realPlugins());
  server.start();
  CHECK(httpGet(server.port(), "/big.bin").first == 413);
  CHECK(httpGet(server.port(), "/pipe").first == 404);
  const auto [status, body] = httpGet(server.port(), "/page.js");
  CHECK(status == 200);
  CHECK(body == content);
  CHECK(httpGet(server.port(), "/health").first == 200);
  server.stop();
  fs::remove_all(root);
}

TEST_CASE("a client that sends faster than the engine handles is throttled, and nothing it sent is lost",
          "[serve][hardening]") {
  serve::ServeOptions o = loopback();
  o.inbound_queue_bytes = 1u << 20;
  serve::Server server(o, vantage::testing::realPlugins());
  server.start();
  WsClient c(server.port());
  REQUIRE(c.receive()->at("op") == "welcome");
  // 40 frames of 2 MiB each: the reader is far ahead of the engine, which parses each.
  const std::string pad(2u << 20, 'x');
  constexpr int kFrames = 40;
  for (int i = 0; i < kFrames; ++i) c.send({{"op", "ping"}, {"id", i}, {"pad", pad}});
  int pongs = 0, throttled = 0;
  for (int i = 0; i < kFrames + 2 && pongs < kFrames; ++i) {
    const auto m = c.receive(std::chrono::seconds(60));
    REQUIRE(m);
    if ((*m)["op"] == "status" && (*m)["code"] == "throttled") ++throttled;
    if ((*m)["op"] == "error") FAIL(m->dump());
    if ((*m)["op"] == "pong") {
      CHECK((*m)["id"] == pongs);  // in order, none lost
      ++pongs;
    }
  }
  CHECK(pongs == kFrames);
  CHECK(throttled == 1);
  CHECK(server.stats().throttled >= 1);
}

TEST_CASE("SIGTERM while the engine is stuck in a relation: the process exits within the grace period",
          "[serve][hardening][signal]") {
  // In a child process, forked before this process starts any thread: it serves with a
  // relation that never returns for an object named LOOP.
  int port_pipe[2];
  REQUIRE(::pipe(port_pipe) == 0);
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    ::close(port_pipe[0]);
    serve::ServeOptions o = loopback();
    o.stop_grace_seconds = 1.0;
    EngineOptions engine;
    engine.plugin_paths = {VANTAGE_TEST_MISBEHAVING_DIR};
    engine.default_search_path = false;
    serve::Server server(o, engine);
    server.start();
    server.stopOnSignals();
    const std::uint16_t port = server.port();
    if (::write(port_pipe[1], &port, sizeof port) != sizeof port) std::_Exit(10);
    server.wait();
    std::_Exit(0);
  }
  ::close(port_pipe[1]);
  std::uint16_t port = 0;
  REQUIRE(::read(port_pipe[0], &port, sizeof port) == sizeof port);
  ::close(port_pipe[0]);
  {
    WsClient c(port);
    REQUIRE(c.receive()->at("op") == "welcome");
    c.send(Json::parse(R"({"op":"update","add":[{"id":"ROBBY","kind":"robot"},{"id":"LOOP","shape":{"sphere":0.1}}]})"));
    // The engine is now inside the relation: a ping is not answered.
    CHECK(!c.receive(std::chrono::milliseconds(500)));
    ::kill(child, SIGTERM);
    const auto signalled = std::chrono::steady_clock::now();
    int status = 0;
    pid_t done = 0;
    while ((done = ::waitpid(child, &status, WNOHANG)) == 0 && std::chrono::steady_clock::now() - signalled < std::chrono::seconds(20))
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (done == 0) {
      ::kill(child, SIGKILL);
      ::waitpid(child, &status, 0);
      FAIL("the server did not exit within 20 s of SIGTERM");
    }
    CHECK(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 3);
    CHECK(std::chrono::steady_clock::now() - signalled >= std::chrono::milliseconds(900));  // it waited its grace
  }
}

TEST_CASE("a stamp in nanoseconds or a clock that jumps is refused, and the server's clock is not wedged",
          "[serve][hardening][clock]") {
  serve::ServeOptions o = loopback();
  o.max_clock_jump_seconds = 600;
  serve::Server server(o, vantage::testing::realPlugins());
  server.start();
  WsClient c(server.port());
  REQUIRE(c.receive()->at("op") == "welcome");
  auto update = [&](double time, const std::string& id) {
    return c.request({{"op", "update"}, {"time", time}, {"add", {{{"id", id}, {"shape", {{"sphere", 0.05}}}}}}}, id);
  };
  // Epoch seconds are a clock like any other.
  REQUIRE(update(1.7e9, "A")["op"] == "updated");
  // Nanoseconds sent as seconds: refused, and the next update in seconds is still taken.
  const Json ns = update(1.7e18, "B");
  CHECK(ns["op"] == "error");
  CHECK(ns["field"] == "time");
  CHECK_THAT(ns["message"].get<std::string>(), Catch::Contains("nanoseconds"));
  CHECK(update(1.7e9 + 1, "C")["op"] == "updated");
  // A jump of a day ahead: refused; ten seconds on: taken.
  const Json jump = update(1.7e9 + 86400, "D");
  CHECK(jump["op"] == "error");
  CHECK_THAT(jump["message"].get<std::string>(), Catch::Contains("jumps") && Catch::Contains("--max-clock-jump"));
  CHECK(update(1.7e9 + 11, "E")["op"] == "updated");
  // A header stamp in nanoseconds, the same.
  const Json stamped = c.request(Json::parse(R"({"op":"update","transforms":[{"header":{"stamp":1.7e18},"child_frame_id":"A",
      "transform":{"translation":{"x":1,"y":0,"z":0}}}]})"), "stamped");
  CHECK(stamped["op"] == "error");
  CHECK(stamped["field"] == "transforms");
  const Json scene = c.request({{"op", "scene"}}, "scene");
  CHECK(scene["entities"].size() == 3);  // A, C, E
}

TEST_CASE("two perception sources on different clocks both work, each clock checked on its own",
          "[serve][hardening][clock]") {
  serve::ServeOptions o = loopback();
  o.max_clock_jump_seconds = 600;
  serve::Server server(o, vantage::testing::realPlugins());
  server.start();
  WsClient cam(server.port()), lidar(server.port());
  REQUIRE(cam.receive()->at("op") == "welcome");
  REQUIRE(lidar.receive()->at("op") == "welcome");
  auto update = [](WsClient& c, double time, const std::string& id, const std::string& source = "") {
    Json m{{"op", "update"}, {"time", time}, {"add", {{{"id", id}, {"shape", {{"sphere", 0.05}}}}}}};
    if (!source.empty()) m["source"] = source;
    return c.request(m, id);
  };
  // The camera on epoch seconds, the lidar on seconds since its boot: both taken, the
  // lidar's offset onto the scene's clock, the scene's time never going back.
  const Json a = update(cam, 1.7e9, "A");
  REQUIRE(a["op"] == "updated");
  const Json b = update(lidar, 12.0, "B");
  REQUIRE(b["op"] == "updated");
  CHECK(b["time"].get<double>() >= 1.7e9);
  CHECK(b["source_time"] == 12.0);
  const Json c = update(cam, 1.7e9 + 1, "C");
  REQUIRE(c["op"] == "updated");
  const Json d = update(lidar, 13.0, "D");
  REQUIRE(d["op"] == "updated");
  CHECK(d["time"].get<double>() >= c["time"].get<double>());
  CHECK(d["time"].get<double>() - b["time"].get<double>() == Approx(1.0).margin(1e-6));
  // Each source's own time only goes forward, and jumps are bounded per source.
  const Json back = update(lidar, 11.0, "E");
  CHECK(back["op"] == "error");
  CHECK_THAT(back["message"].get<std::string>(), Catch::Contains("connection") && Catch::Contains("only goes forward"));
  const Json jump = update(cam, 1.7e9 + 86400, "F");
  CHECK(jump["op"] == "error");
  CHECK_THAT(jump["message"].get<std::string>(), Catch::Contains("--max-clock-jump"));
  // A named source is one clock whatever connection carries it; two on the scene's clock,
  // slightly out of order, are both taken at the scene's latest time.
  REQUIRE(update(cam, 1.7e9 + 2, "G", "arm_camera")["op"] == "updated");
  const Json late = update(lidar, 1.7e9 + 1.95, "H", "head_camera");
  REQUIRE(late["op"] == "updated");
  CHECK(late["time"].get<double>() >= 1.7e9 + 2);
  CHECK(update(lidar, 1.7e9 + 1.9, "I", "arm_camera")["op"] == "error");  // behind arm_camera's own
  const Json bad = update(cam, 1.7e9 + 3, "J", "not a name");
  CHECK(bad["op"] == "error");
  CHECK(bad["field"] == "source");
  const Json health = Json::parse(vantage::testing::httpGet(server.port(), "/health").second);
  CHECK(health["clock_sources"].contains("arm_camera"));
  CHECK(health["clock_sources"].contains("head_camera"));
  const Json scene = cam.request({{"op", "scene"}}, "scene");
  CHECK(scene["entities"].size() == 6);  // A B C D G H
}
