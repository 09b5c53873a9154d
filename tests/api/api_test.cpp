// The HTTP API through real HTTP: the server runs in this process on a free port (or as a
// child process where it must be killed), with a fresh data directory per test. With
// FACET_TEST_DATABASE_URL (a libpq connection string to a scratch PostgreSQL, as ctest's
// api_tests_postgres gives), every server runs on the PostgreSQL store instead, each test
// in a database of its own: the same tests pass against both stores.
#include "tests/server_test_util.h"  // Eigen before <httplib.h> (whose <resolv.h> defines _res)

#include <gtest/gtest.h>
#include <httplib.h>
#include <signal.h>
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <libpq-fe.h>
#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <map>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>
#include <thread>

#include "core/io/mesh_io.h"
#include "server/http/server.h"

namespace facet {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using testing::big_mesh;
using testing::data_path;
using testing::free_port;
using Clock = std::chrono::steady_clock;

std::string fresh_dir(const std::string& name) {
  const fs::path p = fs::path(FACET_TEST_OUTPUT_DIR) / ("api-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

std::string file_bytes(const std::string& path) { return io::read_file(path); }

const char* test_database_url() {
  const char* v = std::getenv("FACET_TEST_DATABASE_URL");
  return v && *v ? v : nullptr;
}

std::string database_name(const std::string& name) {
  std::string db = "t_";
  for (char ch : name) db += std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
  return db + "_" + std::to_string(::getpid());
}

// A new, empty database on the test server; its connection string.
std::string fresh_database(const std::string& name) {
  const std::string db = database_name(name);
  PGconn* c = PQconnectdb(test_database_url());
  EXPECT_EQ(PQstatus(c), CONNECTION_OK) << PQerrorMessage(c);
  for (const std::string& sql : {"DROP DATABASE IF EXISTS " + db + " WITH (FORCE)", "CREATE DATABASE " + db}) {
    PGresult* r = PQexec(c, sql.c_str());
    EXPECT_EQ(PQresultStatus(r), PGRES_COMMAND_OK) << PQerrorMessage(c);
    PQclear(r);
  }
  PQfinish(c);
  return std::string(test_database_url()) + " dbname=" + db;  // the last dbname counts
}

// A server in this process.
struct TestServer {
  explicit TestServer(const std::string& name, http::ServerOptions o = {}) {
    o.host = "127.0.0.1";
    o.port = 0;
    if (o.data_dir == "data") o.data_dir = fresh_dir(name);
    if (test_database_url() && o.store == "sqlite") {
      o.store = "postgres";
      o.database_url = fresh_database(name);
    }
    if (o.workers == 0) o.workers = 2;
    o.log_requests = false;
    o.proto_dir = std::string(FACET_SOURCE_DIR) + "/proto";
    o.shutdown_grace_seconds = 0;
    server = std::make_unique<http::Server>(o);
    port = server->bind();
    thread = std::thread([this] { server->listen(); });
    client = std::make_unique<httplib::Client>("127.0.0.1", port);
    client->set_read_timeout(60);
  }
  ~TestServer() {
    server->stop();
    thread.join();
  }
  std::unique_ptr<http::Server> server;
  int port = 0;
  std::thread thread;
  std::unique_ptr<httplib::Client> client;
};

json body(const httplib::Result& r) { return json::parse(r->body); }

void expect_problem(const httplib::Result& r, int status, const std::string& part = "") {
  ASSERT_TRUE(r) << "no response";
  EXPECT_EQ(r->status, status) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json");
  const json p = json::parse(r->body);
  EXPECT_EQ(p["status"], status);
  EXPECT_TRUE(p.contains("title") && p.contains("detail") && p.contains("type"));
  if (!part.empty()) {
    EXPECT_NE(r->body.find(part), std::string::npos) << r->body;
  }
}

std::string upload(httplib::Client& c, const std::string& bytes, const std::string& query = "", int expect = 201) {
  auto r = c.Post(("/v1/meshes" + query).c_str(), bytes, "application/octet-stream");
  EXPECT_TRUE(r);
  if (!r) return "";
  EXPECT_EQ(r->status, expect) << r->body;
  return r->status == 201 ? body(r)["id"].get<std::string>() : "";
}

json submit(httplib::Client& c, const json& job, const std::string& query = "") {
  auto r = c.Post(("/v1/jobs" + query).c_str(), job.dump(), "application/json");
  EXPECT_TRUE(r);
  EXPECT_TRUE(r->status == 202 || r->status == 200) << r->body;
  return body(r);
}

json wait_for(httplib::Client& c, const std::string& id, double seconds = 60) {
  const auto deadline = Clock::now() + std::chrono::milliseconds(static_cast<long long>(seconds * 1000));
  json rec;
  while (Clock::now() < deadline) {
    auto r = c.Get(("/v1/jobs/" + id).c_str());
    if (r && r->status == 200) {
      rec = body(r);
      const std::string s = rec["status"];
      if (s == "succeeded" || s == "failed" || s == "cancelled") return rec;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return rec;
}

// Polls until the job runs (or 2.5 s pass).
void wait_running(httplib::Client& c, const std::string& id) {
  for (int i = 0; i < 500; ++i) {
    if (body(c.Get(("/v1/jobs/" + id).c_str()))["status"] == "running") return;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

// ---------- the store's queue contract, on SQLite (and on PostgreSQL with the database) ----------

std::unique_ptr<jobs::Store> open_test_store(const std::string& name, std::string* database = nullptr) {
  const std::string dir = fresh_dir(name);
  if (!test_database_url()) return jobs::open_sqlite_store(dir);
  const std::string url = fresh_database(name);
  if (database) *database = url;
  return jobs::open_postgres_store({url, "", dir + "/cache"});
}

jobs::JobRecord queued_job(const std::string& id) {
  jobs::JobRecord j;
  j.id = id;
  j.type = "analyze";
  j.params = json::object();
  j.created_at = jobs::iso_time_now();
  j.version = 1;
  return j;
}

TEST(Store, ClaimsLeasesAndFinishesExactlyOnce) {
  auto store = open_test_store("store-queue");
  std::mutex mu;
  std::vector<std::string> heard;
  store->on_change([&](const std::string& kind, const std::string& id) {
    std::lock_guard lock(mu);
    heard.push_back(kind + ":" + id);
  });
  ASSERT_TRUE(store->enqueue_job(queued_job("j-1"), 10));
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_TRUE(store->enqueue_job(queued_job("j-2"), 10));
  EXPECT_FALSE(store->enqueue_job(queued_job("j-3"), 2)) << "the queue holds its limit";
  EXPECT_EQ(store->queued_jobs(), 2u);

  // Oldest first, one claimant each.
  auto a = store->claim_job("A", 30, 3);
  auto b = store->claim_job("B", 30, 3);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->id, "j-1");
  EXPECT_EQ(b->id, "j-2");
  EXPECT_EQ(a->status, jobs::JobStatus::Running);
  EXPECT_EQ(a->owner, "A");
  EXPECT_EQ(a->attempt, 1);
  EXPECT_FALSE(store->claim_job("C", 30, 3));

  // Only the holder renews and finishes; the end and the result mesh go in together.
  jobs::JobRecord wrong = *a;
  wrong.owner = "C";
  EXPECT_EQ(store->renew_job(wrong, 30), jobs::Store::Lease::Lost);
  a->progress = 0.5;
  a->version += 1;
  EXPECT_EQ(store->renew_job(*a, 30), jobs::Store::Lease::Held);
  EXPECT_EQ(store->get_job("j-1")->progress, 0.5);
  jobs::MeshRecord m;
  m.id = "m-1";
  m.format = "glb";
  m.sha256 = "00";
  m.source_job = "j-1";
  m.created_at = jobs::iso_time_now();
  jobs::JobRecord end = *a;
  end.status = jobs::JobStatus::Succeeded;
  end.result_mesh = "m-1";
  end.version += 1;
  EXPECT_TRUE(store->finish_job(end, m));
  EXPECT_FALSE(store->finish_job(end, m)) << "a second end is refused";
  EXPECT_EQ(store->get_job("j-1")->status, jobs::JobStatus::Succeeded);
  EXPECT_TRUE(store->get_mesh("m-1").has_value());

  // Cancelling: a running job is asked (its holder hears "cancel" and sees it on renewal).
  EXPECT_EQ(store->cancel_job("j-2"), jobs::Store::Cancel::Requested);
  EXPECT_EQ(store->renew_job(*b, 30), jobs::Store::Lease::CancelRequested);
  EXPECT_EQ(store->cancel_job("j-1"), jobs::Store::Cancel::Finished);
  EXPECT_EQ(store->cancel_job("nope"), jobs::Store::Cancel::Unknown);
  ASSERT_TRUE(store->enqueue_job(queued_job("j-4"), 10));
  EXPECT_EQ(store->cancel_job("j-4"), jobs::Store::Cancel::Cancelled);
  EXPECT_EQ(store->get_job("j-4")->status, jobs::JobStatus::Cancelled);
  EXPECT_FALSE(store->claim_job("C", 30, 3)) << "a cancelled job is not claimed";

  // A lease that runs out: another claimant takes the job, and the first one's end is refused.
  ASSERT_TRUE(store->enqueue_job(queued_job("j-5"), 10));
  auto first = store->claim_job("A", 0.2, 3);
  ASSERT_TRUE(first);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  auto second = store->claim_job("B", 30, 3);
  ASSERT_TRUE(second);
  EXPECT_EQ(second->id, "j-5");
  EXPECT_EQ(second->attempt, 2);
  jobs::JobRecord late = *first;
  late.status = jobs::JobStatus::Succeeded;
  EXPECT_FALSE(store->finish_job(late, std::nullopt));
  EXPECT_EQ(store->renew_job(*first, 30), jobs::Store::Lease::Lost);

  // Requeued at shutdown: the attempt does not count; released after a crash: it does.
  jobs::JobRecord back = *second;
  back.status = jobs::JobStatus::Queued;
  EXPECT_TRUE(store->finish_job(back, std::nullopt));
  auto third = store->claim_job("B", 30, 3);
  ASSERT_TRUE(third);
  EXPECT_EQ(third->attempt, 2);
  EXPECT_EQ(store->release_jobs("B"), 2u);  // j-2 and j-5, back in the queue
  // j-2's cancel was asked for before its holder went: it ends cancelled instead of running.
  auto fourth = store->claim_job("C", 0.1, 3);
  ASSERT_TRUE(fourth);
  EXPECT_EQ(fourth->id, "j-5");
  EXPECT_EQ(fourth->attempt, 3);
  EXPECT_EQ(store->get_job("j-2")->status, jobs::JobStatus::Cancelled);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // j-5 was claimed three times and its holders kept disappearing: it fails.
  EXPECT_FALSE(store->claim_job("D", 30, 3));
  const auto failed = store->get_job("j-5");
  EXPECT_EQ(failed->status, jobs::JobStatus::Failed);
  EXPECT_NE(failed->error.find("3 times"), std::string::npos) << failed->error;

  std::this_thread::sleep_for(std::chrono::milliseconds(test_database_url() ? 300 : 0));  // NOTIFY arrives
  store->on_change(nullptr);
  std::lock_guard lock(mu);
  std::string all;
  for (const auto& h : heard) all += h + " ";
  auto heard_one = [&](const std::string& x) { return std::find(heard.begin(), heard.end(), x) != heard.end(); };
  EXPECT_TRUE(heard_one("queued:j-1")) << all;
  EXPECT_TRUE(heard_one("cancel:j-2")) << all;
  EXPECT_TRUE(heard_one("changed:j-1")) << all;
}

TEST(Store, BlobsRoundTripAndUnusedOnesAreRemoved) {
  std::string database;
  auto store = open_test_store("store-blobs", &database);
  auto put = [&](const std::string& bytes) {
    const std::string tmp = store->temp_path();
    std::ofstream(tmp, std::ios::binary) << bytes;
    jobs::Sha256 sha;
    sha.update(bytes.data(), bytes.size());
    return store->commit_blob(tmp, sha.hex());
  };
  const std::string big(3 << 20, 'x');  // over one 1 MiB piece
  const std::string used = put(big), unused = put("left over");
  EXPECT_EQ(put(big), used) << "the same bytes, the same blob";
  jobs::MeshRecord m;
  m.id = "m-1";
  m.format = "obj";
  m.sha256 = used;
  m.bytes = big.size();
  m.created_at = jobs::iso_time_now();
  store->put_mesh(m);
  EXPECT_EQ(io::read_file(store->local_blob(used)), big);
  if (test_database_url()) {
    // A replica with an empty cache reads the large object.
    auto other = jobs::open_postgres_store({database, "", fresh_dir("store-blobs-2") + "/cache"});
    EXPECT_EQ(io::read_file(other->local_blob(used)), big);
    EXPECT_EQ(store->remove_unused_blobs(3600), 0u) << "too young";
    std::this_thread::sleep_for(std::chrono::milliseconds(1100));
    EXPECT_EQ(store->remove_unused_blobs(1), 1u);
    EXPECT_THROW(other->local_blob(unused), std::runtime_error);
    EXPECT_EQ(io::read_file(other->local_blob(used)), big);
  }
  if (test_database_url()) {
    // Blobs in a directory every replica mounts (FACET_ARTIFACT_DIR): one writes, another reads
    // the same file; the last record takes it along.
    const std::string shared = fresh_dir("store-shared");
    auto one = jobs::open_postgres_store({fresh_database("store-shared"), shared, fresh_dir("store-shared-1") + "/cache"});
    const std::string tmp = one->temp_path();
    EXPECT_EQ(tmp.rfind(shared, 0), 0u) << "temporaries on the shared file system, for an atomic rename";
    std::ofstream(tmp, std::ios::binary) << "shared bytes";
    jobs::Sha256 sha;
    sha.update("shared bytes", 12);
    const std::string hash = one->commit_blob(tmp, sha.hex());
    jobs::MeshRecord r = m;
    r.id = "m-shared";
    r.sha256 = hash;
    one->put_mesh(r);
    auto two = jobs::open_postgres_store({std::string(test_database_url()) + " dbname=" + database_name("store-shared"), shared,
                                          fresh_dir("store-shared-2") + "/cache"});
    EXPECT_EQ(io::read_file(two->local_blob(hash)), "shared bytes");
    EXPECT_TRUE(two->delete_mesh("m-shared"));
    EXPECT_FALSE(fs::exists(one->local_blob(hash)));
  }
  EXPECT_TRUE(store->delete_mesh("m-1"));
  if (!test_database_url()) {
    EXPECT_FALSE(fs::exists(store->local_blob(used))) << "the last record took its blob along";
  }
}

TEST(Api, HealthJobTypesAndContract) {
  TestServer s("health");
  auto h = s.client->Get("/healthz");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->status, 200);
  EXPECT_EQ(body(h)["status"], "ok");
  EXPECT_EQ(body(h)["store"], "ok");
  EXPECT_EQ(body(h)["store_kind"], test_database_url() ? "postgres" : "sqlite");
  EXPECT_FALSE(body(h)["replica"].get<std::string>().empty());
  auto live = s.client->Get("/healthz?live=1");
  ASSERT_TRUE(live);
  EXPECT_EQ(live->status, 200);
  EXPECT_FALSE(body(live).contains("store"));  // not asked
  auto t = s.client->Get("/v1/job-types");
  ASSERT_EQ(t->status, 200);
  std::set<std::string> names;
  for (const json& jt : body(t)) {
    names.insert(jt["name"]);
    EXPECT_EQ(jt["schema"]["type"], "object");
  }
  EXPECT_TRUE(names.count("analyze") && names.count("convert"));
  auto o = s.client->Get("/openapi.json");
  ASSERT_EQ(o->status, 200);
  EXPECT_EQ(body(o)["openapi"].get<std::string>().substr(0, 3), "3.1");
  auto m = s.client->Get("/metrics");
  ASSERT_EQ(m->status, 200);
  EXPECT_NE(m->body.find("facet_queue_depth"), std::string::npos);
}

TEST(Api, UploadEveryFormatAndReadStatsBack) {
  TestServer s("upload");
  const std::vector<std::pair<std::string, std::string>> files = {
      {"spot_control_mesh.obj", ""}, {"cube_quads.ply", ""}, {"icosahedron_ascii.stl", ""}, {"icosahedron_binary.stl", "?format=stl"},
      {"cube_vc.off", ""}, {"fairing-cross.off", ""}, {"Box.glb", ""}, {"Box_Draco.glb", ""}, {"Duck.glb", ""}};
  for (const auto& [f, q] : files) {
    const Mesh expected = io::read_mesh_file(data_path(f));
    const std::string id = upload(*s.client, file_bytes(data_path(f)), q);
    auto r = s.client->Get(("/v1/meshes/" + id).c_str());
    ASSERT_EQ(r->status, 200) << f;
    const json m = body(r);
    EXPECT_EQ(m["stats"]["vertices"], expected.num_vertices()) << f;
    EXPECT_EQ(m["stats"]["faces"], expected.num_faces()) << f;
    EXPECT_EQ(m["bytes"], file_bytes(data_path(f)).size());
  }
  // glTF as text with the content type.
  io::WriteOptions plain;
  plain.draco = false;
  auto r = s.client->Post("/v1/meshes", io::write_mesh(testing::tetrahedron(), io::Format::Gltf, plain), "model/gltf+json");
  ASSERT_EQ(r->status, 201) << r->body;
  EXPECT_EQ(body(r)["format"], "gltf");
  EXPECT_EQ(body(r)["stats"]["faces"], 4);
}

TEST(Api, MeshNamesAndTheMeshList) {
  TestServer s("names");
  const std::string obj = file_bytes(data_path("TinyTorus.obj"));
  const std::string a = upload(*s.client, obj, "?name=..%2F..%2Fetc%2Ftorus.obj");
  const std::string b = upload(*s.client, obj, "?name=%ff%fe.obj");  // not UTF-8
  const std::string c = upload(*s.client, obj, "?name=" + std::string(300, 'x'));
  const std::string d = upload(*s.client, obj);
  EXPECT_EQ(body(s.client->Get(("/v1/meshes/" + a).c_str()))["name"], "torus.obj");  // never a path
  EXPECT_EQ(body(s.client->Get(("/v1/meshes/" + b).c_str()))["name"], "\xEF\xBF\xBD\xEF\xBF\xBD.obj");
  EXPECT_EQ(body(s.client->Get(("/v1/meshes/" + c).c_str()))["name"].get<std::string>().size(), 200u);
  EXPECT_FALSE(body(s.client->Get(("/v1/meshes/" + d).c_str())).contains("name"));
  // Newest first; uploads only unless source=all, which lists job results too.
  const json job = submit(*s.client, {{"type", "convert"}, {"input", {{"mesh", a}}}}, "?wait=30");
  ASSERT_EQ(job["status"], "succeeded");
  std::vector<std::string> ids;
  const json listed = body(s.client->Get("/v1/meshes"));
  for (const auto& m : listed["meshes"]) ids.push_back(m["id"]);
  EXPECT_EQ(ids, (std::vector<std::string>{d, c, b, a})) << listed.dump().substr(0, 300);
  const json all = body(s.client->Get("/v1/meshes?source=all&limit=2"))["meshes"];
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0]["id"], job["result"]["mesh"]);
  EXPECT_EQ(all[0]["job"], job["id"]);
  EXPECT_EQ(s.client->Get("/v1/meshes?source=nope")->status, 400);
  EXPECT_EQ(s.client->Get("/v1/meshes?limit=0")->status, 400);
}

TEST(Api, StoreOfSchemaOneIsMigrated) {
  if (test_database_url()) GTEST_SKIP() << "a SQLite migration";
  // A data directory written before meshes had names (schema 1) opens and keeps its meshes.
  const std::string dir = fresh_dir("migrate");
  std::string id, sha;
  {
    TestServer s("migrate-old", [&] { http::ServerOptions o; o.data_dir = dir; return o; }());
    id = upload(*s.client, file_bytes(data_path("TinyTorus.obj")), "?name=t.obj");
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((fs::path(dir) / "facet.sqlite").c_str(), &db), SQLITE_OK);
  const char* downgrade =
      "CREATE TABLE m1 AS SELECT id, format, sha256, bytes, stats, created_at, source_job FROM meshes;"
      "DROP TABLE meshes; ALTER TABLE m1 RENAME TO meshes; UPDATE meta SET value = '1' WHERE key = 'schema_version';";
  ASSERT_EQ(sqlite3_exec(db, downgrade, nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  TestServer s("migrate-new", [&] { http::ServerOptions o; o.data_dir = dir; return o; }());
  auto r = s.client->Get(("/v1/meshes/" + id).c_str());
  ASSERT_EQ(r->status, 200);
  EXPECT_FALSE(body(r).contains("name"));
  EXPECT_EQ(s.client->Get(("/v1/meshes/" + id + "/file?format=obj").c_str())->status, 200);
  const std::string again = upload(*s.client, file_bytes(data_path("TinyTorus.obj")), "?name=u.obj");
  EXPECT_EQ(body(s.client->Get(("/v1/meshes/" + again).c_str()))["name"], "u.obj");
}

TEST(Api, AnalyzeConvertEventsResultChainAndList) {
  TestServer s("jobs");
  const std::string mesh = upload(*s.client, file_bytes(data_path("kitten.off")));
  // analyze, followed on /events to the end
  const json job = submit(*s.client, {{"type", "analyze"}, {"input", {{"mesh", mesh}}}, {"params", {{"color_by", "gaussian"}}}});
  EXPECT_EQ(job["status"], "queued");
  std::string stream;
  auto ev = s.client->Get(("/v1/jobs/" + job["id"].get<std::string>() + "/events").c_str(),
                          [&](const char* data, std::size_t n) {
                            stream.append(data, n);
                            return true;
                          });
  ASSERT_TRUE(ev);
  EXPECT_EQ(ev->get_header_value("Content-Type"), "text/event-stream");
  EXPECT_NE(stream.find("event: status"), std::string::npos);
  EXPECT_NE(stream.find("event: progress"), std::string::npos);
  EXPECT_NE(stream.find("\"status\":\"succeeded\""), std::string::npos) << stream;
  const json done = wait_for(*s.client, job["id"]);
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  EXPECT_EQ(done["result"]["report"]["genus"], 1);
  EXPECT_EQ(done["result"]["report"]["closed"], true);
  // the result, decoded
  auto res = s.client->Get(("/v1/jobs/" + done["id"].get<std::string>() + "/result").c_str());
  ASSERT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type"), "model/gltf-binary");
  const Mesh result = io::read_mesh(res->body, io::Format::Glb, "result.glb");
  EXPECT_EQ(result.num_vertices(), 2500u);
  EXPECT_EQ(result.num_faces(), 5000u);
  EXPECT_EQ(result.colors.values.size() > 0, true);
  EXPECT_NE(res->body.find("\"extras\""), std::string::npos);
  auto obj = s.client->Get(("/v1/jobs/" + done["id"].get<std::string>() + "/result?format=obj").c_str());
  ASSERT_EQ(obj->status, 200);
  EXPECT_EQ(io::read_mesh(obj->body, io::Format::Obj, "r.obj").num_faces(), 5000u);
  // chain: convert the previous result, waiting for it
  const json conv = submit(*s.client, {{"type", "convert"}, {"input", {{"mesh", done["result"]["mesh"]}}}, {"params", {{"draco", false}}}}, "?wait=30");
  ASSERT_EQ(conv["status"], "succeeded") << conv.dump();
  auto plain = s.client->Get(("/v1/jobs/" + conv["id"].get<std::string>() + "/result?draco=false").c_str());
  ASSERT_EQ(plain->status, 200);
  EXPECT_EQ(plain->body.find("KHR_draco_mesh_compression"), std::string::npos);
  EXPECT_EQ(io::read_mesh(plain->body, io::Format::Glb, "p.glb").num_faces(), 5000u);
  // list and filter
  auto all = s.client->Get("/v1/jobs");
  ASSERT_EQ(all->status, 200);
  EXPECT_EQ(body(all)["jobs"].size(), 2u);
  EXPECT_EQ(body(all)["jobs"][0]["id"], conv["id"]);  // newest first
  auto filtered = s.client->Get("/v1/jobs?type=analyze&status=succeeded&limit=5");
  ASSERT_EQ(body(filtered)["jobs"].size(), 1u);
  EXPECT_EQ(body(filtered)["jobs"][0]["id"], done["id"]);
  // mesh file download in another format, then delete
  auto off = s.client->Get(("/v1/meshes/" + mesh + "/file?format=off").c_str());
  ASSERT_EQ(off->status, 200);
  EXPECT_EQ(off->body, file_bytes(data_path("kitten.off")));  // the stored upload, as it came
  auto del = s.client->Delete(("/v1/meshes/" + mesh).c_str());
  EXPECT_EQ(del->status, 204);
  expect_problem(s.client->Get(("/v1/meshes/" + mesh).c_str()), 404);
}

TEST(Api, DecimateJob) {
  TestServer s("decimate");
  const std::string mesh = upload(*s.client, file_bytes(data_path("fandisk.obj")));
  auto bad = s.client->Post("/v1/jobs", json{{"type", "decimate"}, {"input", {{"mesh", mesh}}}}.dump(), "application/json");
  expect_problem(bad, 400, "at least one of target_ratio");
  EXPECT_EQ(body(bad)["errors"][0]["pointer"], "/params");
  expect_problem(s.client->Post("/v1/jobs", json{{"type", "decimate"}, {"input", {{"mesh", mesh}}}, {"params", {{"target_ratio", 0}}}}.dump(), "application/json"),
                 400, "/params/target_ratio");
  const json done = submit(*s.client, {{"type", "decimate"}, {"input", {{"mesh", mesh}}}, {"params", {{"target_ratio", 0.1}}}}, "?wait=60");
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  const json& rep = done["result"]["report"];
  EXPECT_EQ(rep["faces_in"], 12946);
  EXPECT_NEAR(rep["faces_out"].get<double>(), 1295, 13);
  EXPECT_LT(rep["hausdorff_relative"].get<double>(), 0.01);
  const Mesh out = io::read_mesh(s.client->Get(("/v1/jobs/" + done["id"].get<std::string>() + "/result").c_str())->body, io::Format::Glb, "d.glb");
  EXPECT_EQ(out.num_faces(), rep["faces_out"].get<std::size_t>());
}

TEST(Api, SubdivideAndCurveJobs) {
  TestServer s("subdivide");
  const std::string mesh = upload(*s.client, file_bytes(data_path("hole_capsule.off")));
  json done = submit(*s.client, {{"type", "subdivide"}, {"input", {{"mesh", mesh}}}, {"params", {{"scheme", "catmull_clark"}, {"levels", 2}}}}, "?wait=60");
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  EXPECT_EQ(done["result"]["report"]["faces_per_level"], json({76, 304, 1216}));
  const Mesh out = io::read_mesh(s.client->Get(("/v1/jobs/" + done["id"].get<std::string>() + "/result?draco=false").c_str())->body, io::Format::Glb, "s.glb");
  EXPECT_EQ(out.num_faces(), 2 * 1216u);  // quads arrive as triangles
  // Over the face limit: refused before it runs.
  const std::string fandisk = upload(*s.client, file_bytes(data_path("fandisk.obj")));
  auto big = s.client->Post("/v1/jobs", json{{"type", "subdivide"}, {"input", {{"mesh", fandisk}}}, {"params", {{"scheme", "loop"}, {"levels", 8}}}}.dump(), "application/json");
  expect_problem(big, 422, "over the limit");
  expect_problem(s.client->Post("/v1/jobs", json{{"type", "subdivide"}, {"input", {{"mesh", mesh}}}, {"params", {{"scheme", "adaptive"}, {"camera", {{"fov_deg", 200}}}}}}.dump(), "application/json"),
                 400, "/params/camera/fov_deg");
  // A curve needs no input mesh; its result is a LINE_STRIP.
  done = submit(*s.client, {{"type", "curve"}, {"params", {{"kind", "bspline"}, {"points", {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 1, 1}}}}}}, "?wait=60");
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  EXPECT_EQ(done["result"]["report"]["points_out"], 64);
  const Mesh line = io::read_mesh(s.client->Get(("/v1/jobs/" + done["id"].get<std::string>() + "/result").c_str())->body, io::Format::Glb, "c.glb");
  ASSERT_EQ(line.polylines.size(), 1u);
  EXPECT_EQ(line.polylines[0].size(), 64u);
}

TEST(Api, ImplicitJob) {
  TestServer s("implicit");
  const json scene = {{"op", "union"}, {"children", {{{"op", "sphere"}, {"radius", 1}}, {{"op", "box"}, {"min", {0.5, -0.5, -0.5}}, {"max", {2, 0.5, 0.5}}}}}};
  json done = submit(*s.client, {{"type", "implicit"}, {"params", {{"scene", scene}, {"resolution", 64}}}}, "?wait=60");
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  EXPECT_EQ(done["result"]["report"]["watertight"], true);
  const Mesh out = io::read_mesh(s.client->Get(("/v1/jobs/" + done["id"].get<std::string>() + "/result").c_str())->body, io::Format::Glb, "i.glb");
  EXPECT_EQ(out.num_faces(), done["result"]["report"]["triangles"].get<std::size_t>());
  // Errors point at the bad node, before the job is queued.
  auto bad = s.client->Post("/v1/jobs", json{{"type", "implicit"}, {"params", {{"scene", {{"op", "blend"}, {"p", -1}, {"children", {scene}}}}}}}.dump(), "application/json");
  expect_problem(bad, 400, "/params/scene");
  expect_problem(s.client->Post("/v1/jobs", json{{"type", "implicit"}, {"params", {{"scene", scene}, {"resolution", 4000}}}}.dump(), "application/json"),
                 422, "grid of");
  expect_problem(s.client->Post("/v1/jobs", json{{"type", "implicit"}, {"params", json::object()}}.dump(), "application/json"), 400, "/params/scene");
}

TEST(Api, SceneMeshNodesNameStoredMeshes) {
  // An uploaded mesh in a scene: its signed distance, cut by a box, meshed by the implicit
  // job; an unknown id is refused before the job is queued.
  TestServer s("scene-mesh");
  const std::string id = upload(*s.client, file_bytes(data_path("eight.off")), "?format=off");
  const json cut = {{"op", "difference"},
                    {"children", {{{"op", "mesh"}, {"mesh", id}}, {{"op", "box"}, {"min", {-10, -10, 0}}, {"max", {10, 10, 10}}}}}};
  json done = submit(*s.client, {{"type", "implicit"}, {"params", {{"scene", cut}, {"resolution", 32}}}}, "?wait=60");
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  EXPECT_EQ(done["result"]["report"]["watertight"], true);
  EXPECT_EQ(done["result"]["report"]["distance_bound"], true);
  expect_problem(s.client->Post("/v1/jobs", json{{"type", "implicit"}, {"params", {{"scene", {{"op", "mesh"}, {"mesh", "m-nope"}}}}}}.dump(),
                                "application/json"),
                 400, "/params/scene/mesh");
}

TEST(Api, LevelsetJob) {
  TestServer s("levelset");
  const json source = {{"op", "sphere"}, {"radius", 0.5}};
  const json ops = json::array({{{"op", "dilate"}, {"distance", 0.2}}, {{"op", "smooth"}, {"iterations", 5}}, {{"op", "reinitialize"}}});
  json done = submit(*s.client, {{"type", "levelset"}, {"params", {{"source", source}, {"resolution", 64}, {"operations", ops}}}}, "?wait=60");
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  const json& rep = done["result"]["report"];
  EXPECT_EQ(rep["watertight"], true);
  ASSERT_EQ(rep["operations"].size(), 4u);  // the source, then each operation
  EXPECT_EQ(rep["operations"][1]["op"], "dilate");
  EXPECT_NEAR(rep["operations"][1]["volume"].get<double>(), 4.0 / 3 * std::numbers::pi * 0.343, 0.03 * 4.0 / 3 * std::numbers::pi * 0.343);
  EXPECT_LT(rep["gradient_error"].get<double>(), 0.05);
  const Mesh out = io::read_mesh(s.client->Get(("/v1/jobs/" + done["id"].get<std::string>() + "/result").c_str())->body, io::Format::Glb, "l.glb");
  EXPECT_EQ(out.num_faces(), rep["triangles"].get<std::size_t>());
  // From an input mesh instead of a scene: an icosphere of radius 0.5, dilated by 0.1.
  // (Small: this suite also runs under ASan in a Debug build.)
  const std::string ball = upload(*s.client, io::write_mesh(testing::icosphere(4, 0.5), io::Format::Ply), "?format=ply");
  done = submit(*s.client, {{"type", "levelset"}, {"input", {{"mesh", ball}}},
                            {"params", {{"resolution", 40}, {"operations", {{{"op", "dilate"}, {"distance", 0.1}}}}}}}, "?wait=120");
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  EXPECT_EQ(done["result"]["report"]["watertight"], true);
  EXPECT_NEAR(done["result"]["report"]["volume"].get<double>(), 4.0 / 3 * std::numbers::pi * 0.216, 0.03 * 4.0 / 3 * std::numbers::pi * 0.216);
  expect_problem(s.client->Post("/v1/jobs", json{{"type", "levelset"}, {"input", {{"mesh", ball}}}, {"params", {{"source", source}}}}.dump(), "application/json"),
                 400, "not both");
  // Errors name the bad operation or field before the job is queued.
  auto bad = s.client->Post("/v1/jobs", json{{"type", "levelset"}, {"params", {{"source", source}, {"operations", {{{"op", "melt"}}}}}}}.dump(), "application/json");
  expect_problem(bad, 400, "unknown operation 'melt'");
  EXPECT_EQ(body(bad)["errors"][0]["pointer"], "/params/operations/0/op");
  bad = s.client->Post("/v1/jobs", json{{"type", "levelset"}, {"params", {{"source", source}, {"operations", {{{"op", "dilate"}, {"distance", -1}}}}}}}.dump(), "application/json");
  EXPECT_EQ(body(bad)["errors"][0]["pointer"], "/params/operations/0/distance");
  bad = s.client->Post("/v1/jobs", json{{"type", "levelset"}, {"params", {{"source", source}, {"operations", {{{"op", "morph"}, {"time", 1}, {"target", {{"op", "cube"}}}}}}}}}.dump(), "application/json");
  EXPECT_EQ(body(bad)["errors"][0]["pointer"], "/params/operations/0/target/op");
  bad = s.client->Post("/v1/jobs", json{{"type", "levelset"}, {"params", {{"source", source}, {"operations", {{{"op", "advect"}, {"time", 1},
                                   {"velocity", {{"rotation", {{"degrees_per_time", "fast"}}}}}}}}}}}.dump(), "application/json");
  EXPECT_EQ(body(bad)["errors"][0]["pointer"], "/params/operations/0/velocity/rotation/degrees_per_time");
  expect_problem(s.client->Post("/v1/jobs", json{{"type", "levelset"}, {"params", json::object()}}.dump(), "application/json"), 400, "/params/source");
  expect_problem(s.client->Post("/v1/jobs", json{{"type", "levelset"}, {"params", {{"source", source}, {"slice", {{"axis", "z"}, {"position", 9}}}}}}.dump(),
                                "application/json"),
                 400, "/params/slice/position");
  expect_problem(s.client->Get(("/v1/jobs/" + done["id"].get<std::string>() + "/images/slice").c_str()), 404, "no image");
  expect_problem(s.client->Post("/v1/jobs", json{{"type", "levelset"}, {"params", {{"source", source}, {"resolution", 2000}}}}.dump(), "application/json"),
                 422, "grid of");
}

TEST(Api, FluidJob) {
  TestServer s("fluid");
  const json water = {{"op", "box"}, {"min", {0, 0, 0}}, {"max", {0.4, 0.5, 1}}};
  const json params = {{"domain", {{"resolution", 16}}}, {"fluid", water}, {"frames", 6},
                       {"solids", {{"op", "sphere"}, {"center", {0.7, 0.1, 0.5}}, {"radius", 0.15}}}};
  json done = submit(*s.client, {{"type", "fluid"}, {"params", params}}, "?wait=60");
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  const json& rep = done["result"]["report"];
  ASSERT_EQ(rep["per_frame"].size(), 6u);
  EXPECT_EQ(rep["cells"], json::array({16, 16, 16}));
  EXPECT_GT(rep["per_frame"][5]["substeps"].get<int>(), 0);
  const std::string id = done["id"];
  // The GLB holds every frame; a format without animation gets the last one.
  auto glb = s.client->Get(("/v1/jobs/" + id + "/result").c_str());
  ASSERT_EQ(glb->status, 200);
  EXPECT_NE(glb->body.find("\"animations\""), std::string::npos);
  const Mesh last = io::read_mesh(s.client->Get(("/v1/jobs/" + id + "/result?format=obj").c_str())->body, io::Format::Obj, "f.obj");
  EXPECT_EQ(last.num_faces(), rep["per_frame"][5]["triangles"].get<std::size_t>());
  // Bad parameters name their field; a grid over the cell limit is refused before it runs.
  auto bad = s.client->Post("/v1/jobs", json{{"type", "fluid"}, {"params", {{"fluid", {{"op", "blob"}}}}}}.dump(), "application/json");
  expect_problem(bad, 400, "/params/fluid/op");
  expect_problem(s.client->Post("/v1/jobs", json{{"type", "fluid"}, {"params", json::object()}}.dump(), "application/json"), 400, "/params/fluid");
  expect_problem(s.client->Post("/v1/jobs", json{{"type", "fluid"}, {"params", {{"fluid", water}, {"domain", {{"resolution", 1024}}}}}}.dump(),
                                "application/json"),
                 422, "grid of");
  // A long simulation is cancelled within a second.
  const json long_job = submit(*s.client, {{"type", "fluid"}, {"params", {{"fluid", water}, {"domain", {{"resolution", 32}}}, {"frames", 5000}}}});
  wait_running(*s.client, long_job["id"]);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto t0 = Clock::now();
  ASSERT_EQ(s.client->Delete(("/v1/jobs/" + long_job["id"].get<std::string>()).c_str())->status, 202);
  EXPECT_EQ(wait_for(*s.client, long_job["id"], 5)["status"], "cancelled");
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 1.0);
}

TEST(Api, CancelQueuedAndRunningJobs) {
  http::ServerOptions o;
  o.workers = 1;
  TestServer s("cancel", o);
  const std::string mesh = upload(*s.client, big_mesh(), "?format=ply");
  const json running = submit(*s.client, {{"type", "analyze"}, {"input", {{"mesh", mesh}}}});
  const json queued = submit(*s.client, {{"type", "analyze"}, {"input", {{"mesh", mesh}}}});
  auto dq = s.client->Delete(("/v1/jobs/" + queued["id"].get<std::string>()).c_str());
  ASSERT_EQ(dq->status, 202);
  EXPECT_EQ(body(dq)["status"], "cancelled");
  // Wait until the first one runs, then cancel it: it must end cancelled within a second.
  wait_running(*s.client, running["id"]);
  const auto t0 = Clock::now();
  auto dr = s.client->Delete(("/v1/jobs/" + running["id"].get<std::string>()).c_str());
  ASSERT_EQ(dr->status, 202) << dr->body;
  const json end = wait_for(*s.client, running["id"], 5);
  EXPECT_EQ(end["status"], "cancelled");
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 1.0);
  expect_problem(s.client->Delete(("/v1/jobs/" + running["id"].get<std::string>()).c_str()), 409, "already ended");
  expect_problem(s.client->Get(("/v1/jobs/" + queued["id"].get<std::string>() + "/result").c_str()), 409);
}

TEST(Api, SeveralListenersFollowOneJob) {
  http::ServerOptions o;
  o.workers = 1;
  TestServer s("listeners", o);
  const std::string mesh = upload(*s.client, big_mesh(), "?format=ply");
  const json job = submit(*s.client, {{"type", "analyze"}, {"input", {{"mesh", mesh}}}});
  std::vector<std::string> streams(3);
  std::vector<std::thread> listeners;
  for (auto& stream : streams)
    listeners.emplace_back([&] {
      httplib::Client c("127.0.0.1", s.port);
      c.set_read_timeout(60);
      c.Get(("/v1/jobs/" + job["id"].get<std::string>() + "/events").c_str(), [&](const char* d, std::size_t n) {
        stream.append(d, n);
        return true;
      });
    });
  for (auto& t : listeners) t.join();
  for (const auto& stream : streams) {
    EXPECT_NE(stream.find("\"status\":\"running\""), std::string::npos) << stream.substr(0, 400);
    EXPECT_NE(stream.find("\"status\":\"succeeded\""), std::string::npos);
    EXPECT_GE(std::count(stream.begin(), stream.end(), '\n'), 6);  // several progress events
  }
}

TEST(Api, RunTimeLimitFailsTheJob) {
  http::ServerOptions o;
  o.limits.max_job_seconds = 0.05;
  TestServer s("timeout", o);
  const std::string mesh = upload(*s.client, big_mesh(), "?format=ply");
  const json end = wait_for(*s.client, submit(*s.client, {{"type", "analyze"}, {"input", {{"mesh", mesh}}}})["id"], 10);
  EXPECT_EQ(end["status"], "failed");
  EXPECT_NE(end["error"].get<std::string>().find("run time limit"), std::string::npos) << end.dump();
}

TEST(Api, ErrorPathsAnswerProblemJsonAndTheServerStaysUp) {
  http::ServerOptions o;
  o.limits.max_upload_bytes = 100000;
  o.limits.max_faces = 1000;
  o.limits.max_queued = 2;
  o.workers = 1;
  TestServer s("errors", o);
  auto& c = *s.client;
  auto healthy = [&] {
    auto h = c.Get("/healthz");
    ASSERT_TRUE(h);
    EXPECT_EQ(h->status, 200);
  };
  expect_problem(c.Post("/v1/jobs", "{\"type\": ", "application/json"), 400, "not valid JSON");
  healthy();
  expect_problem(c.Post("/v1/jobs", R"({"type": "frobnicate"})", "application/json"), 400, "unknown job type");
  healthy();
  const std::string mesh = upload(c, file_bytes(data_path("spot_control_mesh.obj")));
  auto bad = c.Post("/v1/jobs", json{{"type", "analyze"}, {"input", {{"mesh", mesh}}}, {"params", {{"curvature", 3}}}}.dump(), "application/json");
  expect_problem(bad, 400);
  EXPECT_EQ(body(bad)["errors"][0]["pointer"], "/params/curvature");
  healthy();
  expect_problem(c.Post("/v1/jobs", json{{"type", "analyze"}, {"input", {{"mesh", "m-nope"}}}}.dump(), "application/json"), 400, "/input/mesh");
  expect_problem(c.Get("/v1/jobs/j-unknown"), 404);
  expect_problem(c.Get("/v1/jobs/j-unknown/result"), 404);
  expect_problem(c.Get("/v1/meshes/m-unknown/file"), 404);
  expect_problem(c.Delete("/v1/meshes/m-unknown"), 404);
  expect_problem(c.Get("/v1/no-such-route"), 404);
  healthy();
  // over the upload limit: answered, not hung
  const auto t0 = Clock::now();
  expect_problem(c.Post("/v1/meshes", std::string(200000, 'v'), "application/octet-stream"), 413, "FACET_MAX_UPLOAD_BYTES");
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 5.0);
  healthy();
  // garbage and over-limit meshes: 422 naming the problem
  expect_problem(c.Post("/v1/meshes", std::string("\x01\x02garbage\xff\xfe", 11), "application/octet-stream"), 422, "not a mesh");
  expect_problem(c.Post("/v1/meshes?format=obj", "v 0 0 0\nv 1 0 0\nf 1 2 7\n", "text/plain"), 422, "upload.obj:3");
  expect_problem(c.Post("/v1/meshes", file_bytes(data_path("eight.off")), "application/octet-stream"), 422, "FACET_MAX_FACES");
  expect_problem(c.Post("/v1/meshes?format=xyz", "v 0 0 0", "text/plain"), 400, "?format");
  healthy();
  // queue full: 429 with Retry-After (one running, two queued)
  const json job = {{"type", "analyze"}, {"input", {{"mesh", mesh}}}};
  int accepted = 0, refused = 0;
  std::string retry_after;
  for (int i = 0; i < 20 && refused == 0; ++i) {
    auto r = c.Post("/v1/jobs", job.dump(), "application/json");
    if (r->status == 202) ++accepted;
    if (r->status == 429) {
      ++refused;
      retry_after = r->get_header_value("Retry-After");
      expect_problem(r, 429, "FACET_MAX_QUEUED_JOBS");
    }
  }
  EXPECT_EQ(refused, 1);
  EXPECT_GE(accepted, 2);
  EXPECT_FALSE(retry_after.empty());
  EXPECT_GE(std::stoi(retry_after), 1);
  healthy();
  expect_problem(c.Get("/v1/jobs?status=sleeping"), 400);
  expect_problem(c.Post("/v1/jobs?wait=abc", job.dump(), "application/json"), 400, "?wait");
}

TEST(Api, BearerTokens) {
  http::ServerOptions o;
  o.api_keys = {"s3cret", "other"};
  TestServer s("auth", o);
  auto& c = *s.client;
  expect_problem(c.Get("/v1/jobs"), 401, "API key");
  httplib::Headers wrong = {{"Authorization", "Bearer nope"}};
  expect_problem(c.Get("/v1/jobs", wrong), 401);
  httplib::Headers right = {{"Authorization", "Bearer other"}};
  auto r = c.Get("/v1/jobs", right);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(c.Get("/healthz")->status, 200);  // health stays open for probes
}

TEST(Api, CorsWhenConfigured) {
  http::ServerOptions o;
  o.cors_origin = "https://example.org";
  TestServer s("cors", o);
  auto r = s.client->Get("/v1/job-types");
  EXPECT_EQ(r->get_header_value("Access-Control-Allow-Origin"), "https://example.org");
  auto pre = s.client->Options("/v1/jobs");
  EXPECT_EQ(pre->status, 204);
  EXPECT_NE(pre->get_header_value("Access-Control-Allow-Methods").find("POST"), std::string::npos);
}

TEST(Api, TwoHundredJobsFromSixteenThreads) {
  http::ServerOptions o;
  o.workers = 2;
  TestServer s("concurrency", o);
  const std::string mesh = upload(*s.client, io::write_mesh(testing::icosphere(2), io::Format::Ply), "?format=ply");
  std::mutex mu;
  std::vector<std::string> ids;
  std::atomic<int> health_failures{0};
  std::atomic<bool> done{false};
  std::thread prober([&] {
    httplib::Client c("127.0.0.1", s.port);
    while (!done) {
      auto h = c.Get("/healthz");
      if (!h || h->status != 200) ++health_failures;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
  std::vector<std::thread> clients;
  for (int t = 0; t < 16; ++t)
    clients.emplace_back([&, t] {
      httplib::Client c("127.0.0.1", s.port);
      for (int i = 0; i < 200 / 16 + (t < 200 % 16 ? 1 : 0); ++i) {
        auto r = c.Post("/v1/jobs", json{{"type", t % 2 ? "analyze" : "convert"}, {"input", {{"mesh", mesh}}}}.dump(), "application/json");
        if (r && r->status == 202) {
          std::lock_guard lock(mu);
          ids.push_back(json::parse(r->body)["id"]);
        } else {
          ADD_FAILURE() << "submit failed: " << (r ? std::to_string(r->status) + " " + r->body : httplib::to_string(r.error()));
        }
      }
    });
  for (auto& t : clients) t.join();
  ASSERT_EQ(ids.size(), 200u);
  EXPECT_EQ(std::set<std::string>(ids.begin(), ids.end()).size(), 200u);
  for (const auto& id : ids) EXPECT_EQ(wait_for(*s.client, id, 120)["status"], "succeeded") << id;
  done = true;
  prober.join();
  EXPECT_EQ(health_failures, 0);
  auto list = s.client->Get("/v1/jobs?limit=1000");
  EXPECT_EQ(body(list)["jobs"].size(), 200u);
}

// ---------- as a child process: SIGKILL and SIGTERM ----------


// On PostgreSQL the child keeps its replica id across restarts, so it takes its own jobs back.
pid_t start_child(const std::string& data, int port, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {"--port", std::to_string(port), "--data", data, "--workers", "1", "--quiet-log"};
  if (test_database_url()) {
    static std::map<std::string, std::string> databases;  // one per data directory
    std::string& url = databases[data];
    if (url.empty()) url = fresh_database(fs::path(data).filename().string());
    args.insert(args.end(), {"--store", "postgres", "--database-url", url, "--replica-id", "child"});
  }
  args.insert(args.end(), extra.begin(), extra.end());
  std::string error;
  const pid_t pid = testing::start_facet_serve(args, "/dev/null", port, 10, error);
  if (!error.empty()) ADD_FAILURE() << error;
  return pid;
}

TEST(Api, SurvivesSigkillMidJob) {
  const std::string data = fresh_dir("durability");
  const int port = free_port();
  pid_t pid = start_child(data, port);
  ASSERT_GT(pid, 0);
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(60);
  c.set_connection_timeout(5);
  const std::string small = upload(c, file_bytes(data_path("spot_triangulated.obj")));
  const json first = submit(c, {{"type", "analyze"}, {"input", {{"mesh", small}}}}, "?wait=30");
  ASSERT_EQ(first["status"], "succeeded");
  const std::string result_before = c.Get(("/v1/jobs/" + first["id"].get<std::string>() + "/result").c_str())->body;
  const std::string mesh_before = c.Get(("/v1/meshes/" + small + "/file?format=obj").c_str())->body;
  const std::string big = upload(c, big_mesh(), "?format=ply");
  const json slow = submit(c, {{"type", "analyze"}, {"input", {{"mesh", big}}}});
  wait_running(c, slow["id"]);
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  pid = start_child(data, port);
  const json after = wait_for(c, slow["id"], 60);
  EXPECT_EQ(after["status"], "succeeded") << after.dump();
  EXPECT_EQ(c.Get(("/v1/jobs/" + first["id"].get<std::string>() + "/result").c_str())->body, result_before);
  EXPECT_EQ(c.Get(("/v1/meshes/" + small + "/file?format=obj").c_str())->body, mesh_before);
  EXPECT_EQ(body(c.Get(("/v1/jobs/" + first["id"].get<std::string>()).c_str()))["status"], "succeeded");
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  const fs::path tmp = fs::path(data) / (test_database_url() ? "cache/tmp" : "tmp");
  ASSERT_TRUE(fs::is_directory(tmp));
  for (const auto& e : fs::directory_iterator(tmp)) ADD_FAILURE() << "left behind: " << e.path();
}

TEST(Api, SigtermRequeuesRunningJobs) {
  const std::string data = fresh_dir("sigterm");
  const int port = free_port();
  pid_t pid = start_child(data, port, {"--grace", "0"});
  ASSERT_GT(pid, 0);
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(60);
  c.set_connection_timeout(5);
  const std::string big = upload(c, big_mesh(), "?format=ply");
  const json slow = submit(c, {{"type", "analyze"}, {"input", {{"mesh", big}}}});
  wait_running(c, slow["id"]);
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  pid = start_child(data, port);
  EXPECT_EQ(wait_for(c, slow["id"], 60)["status"], "succeeded");
  ::kill(pid, SIGTERM);
  ::waitpid(pid, nullptr, 0);
}

}  // namespace
}  // namespace facet
