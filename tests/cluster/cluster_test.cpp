// Facet as a cluster, for real: a PostgreSQL of its own (scripts/pg-test-cluster: initdb in
// the build folder, run as the unprivileged user postgres), three `facet serve --store
// postgres` replicas on loopback, and Debian's nginx in front of them. Jobs cross replicas,
// 300 jobs finish exactly once, a replica killed mid-job has its job finished by another and
// rejoins, and PostgreSQL restarted mid-run makes jobs wait and resume.
#include "tests/server_test_util.h"  // Eigen before <httplib.h> (whose <resolv.h> defines _res)

#include <gtest/gtest.h>
#include <httplib.h>
#include <libpq-fe.h>
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/io/mesh_io.h"

namespace facet {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using testing::big_mesh;
using testing::free_port;

constexpr int kPgPort = 25434;  // below the ephemeral range (32768–60999), where a client socket could hold it
constexpr int kReplicas = 3;
constexpr double kLeaseSeconds = 2;


int sh(const std::string& cmd) { return std::system(cmd.c_str()); }

const fs::path& dir() {
  static const fs::path d = FACET_CLUSTER_DIR;
  return d;
}

std::string pg_script() { return std::string(FACET_SOURCE_DIR) + "/scripts/pg-test-cluster"; }
std::string database_url() { return "host=127.0.0.1 port=" + std::to_string(kPgPort) + " user=facet dbname=cluster"; }

// SQL on the cluster's database, for what the API does not show (lease owners, attempts).
std::vector<std::vector<std::string>> sql(const std::string& query) {
  PGconn* c = PQconnectdb(database_url().c_str());
  std::vector<std::vector<std::string>> rows;
  if (PQstatus(c) != CONNECTION_OK) {
    ADD_FAILURE() << PQerrorMessage(c);
    PQfinish(c);
    return rows;
  }
  PGresult* r = PQexec(c, query.c_str());
  if (PQresultStatus(r) != PGRES_TUPLES_OK && PQresultStatus(r) != PGRES_COMMAND_OK) ADD_FAILURE() << query << ": " << PQerrorMessage(c);
  for (int i = 0; i < PQntuples(r); ++i) {
    rows.emplace_back();
    for (int j = 0; j < PQnfields(r); ++j) rows.back().push_back(PQgetvalue(r, i, j));
  }
  PQclear(r);
  PQfinish(c);
  return rows;
}
std::string sql_value(const std::string& query) {
  auto rows = sql(query);
  return rows.empty() || rows[0].empty() ? std::string() : rows[0][0];
}

struct Replica {
  std::string id;
  int port = 0;
  pid_t pid = -1;

  void start() {
    const std::string data = (dir() / id).string();
    const std::vector<std::string> args = {"--port", std::to_string(port), "--data", data, "--workers", "2", "--store", "postgres",
                                           "--database-url", database_url(), "--replica-id", id, "--lease-seconds",
                                           std::to_string(kLeaseSeconds), "--grace", "0", "--quiet-log"};
    std::string error;
    pid = testing::start_facet_serve(args, (dir() / (id + ".log")).string(), port, 30, error);
    if (!error.empty()) ADD_FAILURE() << "replica " << id << ": " << error;
  }
  void kill(int sig) {
    if (pid <= 0) return;
    ::kill(pid, sig);
    ::waitpid(pid, nullptr, 0);
    pid = -1;
  }
  std::unique_ptr<httplib::Client> client() const {
    auto c = std::make_unique<httplib::Client>("127.0.0.1", port);
    c->set_read_timeout(60);
    c->set_connection_timeout(5);
    return c;
  }
};

class Cluster : public ::testing::Test {
 public:
  static void SetUpTestSuite() {
    sh(pg_script() + " stop " + (dir() / "pg").string());
    fs::remove_all(dir());
    fs::create_directories(dir());
    ASSERT_EQ(sh(pg_script() + " start " + (dir() / "pg").string() + " " + std::to_string(kPgPort)), 0) << "PostgreSQL did not start";
    std::string create = "psql -q 'host=127.0.0.1 user=facet dbname=postgres port=";
    create += std::to_string(kPgPort);
    create += "' -c 'CREATE DATABASE cluster' >/dev/null";
    ASSERT_EQ(sh(create), 0);
    replicas_.resize(kReplicas);
    for (int i = 0; i < kReplicas; ++i) {
      replicas_[i].id = std::string("r").append(std::to_string(i));
      replicas_[i].port = free_port();
    }
    // All three at once on a new database: the migrations run once, under the advisory lock.
    std::vector<std::thread> starting;
    for (auto& r : replicas_) starting.emplace_back([&r] { r.start(); });
    for (auto& t : starting) t.join();
    start_nginx();
  }

  static void TearDownTestSuite() {
    for (auto& r : replicas_) r.kill(SIGTERM);
    if (nginx_pid_ > 0) {
      ::kill(nginx_pid_, SIGQUIT);
      ::waitpid(nginx_pid_, nullptr, 0);
    }
    sh(pg_script() + " stop " + (dir() / "pg").string());
  }

  // nginx in front: round robin; a replica that refuses connections is skipped for 2 s;
  // event streams pass through unbuffered.
  static void start_nginx() {
    balancer_port_ = free_port();
    const fs::path n = dir() / "nginx";
    fs::create_directories(n / "tmp");
    std::ofstream conf(n / "nginx.conf");
    conf << "pid " << (n / "nginx.pid").string() << ";\nerror_log " << (n / "error.log").string() << " warn;\n"
         << "events { worker_connections 1024; }\nhttp {\n  access_log off;\n"
         << "  client_body_temp_path " << (n / "tmp").string() << ";\n  proxy_temp_path " << (n / "tmp").string() << ";\n"
         << "  fastcgi_temp_path " << (n / "tmp").string() << ";\n  uwsgi_temp_path " << (n / "tmp").string() << ";\n"
         << "  scgi_temp_path " << (n / "tmp").string() << ";\n  client_max_body_size 256m;\n  upstream facet {\n";
    for (const auto& r : replicas_) conf << "    server 127.0.0.1:" << r.port << " max_fails=1 fail_timeout=2s;\n";
    conf << "  }\n  server {\n    listen 127.0.0.1:" << balancer_port_ << ";\n    location / {\n"
         << "      proxy_pass http://facet;\n      proxy_http_version 1.1;\n      proxy_set_header Connection \"\";\n"
         << "      proxy_buffering off;\n      proxy_request_buffering off;\n      proxy_read_timeout 120s;\n"
         << "      proxy_next_upstream error timeout http_502;\n    }\n  }\n}\n";
    conf.close();
    nginx_pid_ = fork();
    if (nginx_pid_ == 0) {
      const std::string prefix = n.string() + "/", file = (n / "nginx.conf").string();
      const int log = ::open((n / "stderr.log").c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      dup2(log, 2);
      execl(FACET_NGINX, "nginx", "-p", prefix.c_str(), "-c", file.c_str(), "-g", "daemon off; master_process off;", nullptr);
      _exit(127);
    }
    httplib::Client c("127.0.0.1", balancer_port_);
    for (int i = 0; i < 200; ++i) {
      auto h = c.Get("/healthz");
      if (h && h->status == 200) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    FAIL() << "nginx did not start (see " << (n / "error.log") << ")";
  }

  static std::unique_ptr<httplib::Client> balancer() {
    auto c = std::make_unique<httplib::Client>("127.0.0.1", balancer_port_);
    c->set_read_timeout(60);
    c->set_connection_timeout(5);
    return c;
  }

  static std::string upload(httplib::Client& c, const std::string& bytes, const std::string& query) {
    auto r = c.Post(("/v1/meshes" + query).c_str(), bytes, "application/octet-stream");
    EXPECT_TRUE(r && r->status == 201) << (r ? r->body : httplib::to_string(r.error()));
    return r && r->status == 201 ? json::parse(r->body)["id"].get<std::string>() : "";
  }
  static std::string submit(httplib::Client& c, const json& job) {
    auto r = c.Post("/v1/jobs", job.dump(), "application/json");
    EXPECT_TRUE(r && r->status == 202) << (r ? r->body : httplib::to_string(r.error()));
    return r && r->status == 202 ? json::parse(r->body)["id"].get<std::string>() : "";
  }
  static json wait_for(httplib::Client& c, const std::string& id, double seconds) {
    const auto deadline = Clock::now() + std::chrono::milliseconds(static_cast<long long>(seconds * 1000));
    json rec;
    while (Clock::now() < deadline) {
      auto r = c.Get(("/v1/jobs/" + id).c_str());
      if (r && r->status == 200) {
        rec = json::parse(r->body);
        const std::string s = rec["status"];
        if (s == "succeeded" || s == "failed" || s == "cancelled") return rec;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return rec;
  }
  // Waits until the job runs; returns the replica holding it.
  static std::string wait_owner(const std::string& id) {
    for (int i = 0; i < 400; ++i) {
      auto rows = sql("SELECT owner FROM jobs WHERE id = '" + id + "' AND status = 'running'");
      if (!rows.empty() && !rows[0][0].empty()) return rows[0][0];
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    return "";
  }
  static Replica& replica(const std::string& id) {
    for (auto& r : replicas_)
      if (r.id == id) return r;
    throw std::runtime_error("no replica " + id);
  }


  static std::vector<Replica> replicas_;
  static int balancer_port_;
  static pid_t nginx_pid_;
};

std::vector<Replica> Cluster::replicas_;
int Cluster::balancer_port_ = 0;
pid_t Cluster::nginx_pid_ = -1;

TEST_F(Cluster, AJobIsSeenFollowedFetchedAndCancelledThroughEveryReplica) {
  auto a = replicas_[0].client(), b = replicas_[1].client(), c = replicas_[2].client();
  const std::string obj = io::read_file(testing::data_path("spot_triangulated.obj"));
  const std::string mesh = upload(*a, obj, "?name=spot.obj");
  // The record and the file from the other replicas (the file from PostgreSQL's large object).
  for (auto* cl : {b.get(), c.get()}) {
    auto r = cl->Get(("/v1/meshes/" + mesh + "/file?format=obj").c_str());
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
    EXPECT_EQ(r->body, obj);
  }
  const std::string id = submit(*b, {{"type", "decimate"}, {"input", {{"mesh", mesh}}}, {"params", {{"target_ratio", 0.25}}}});
  // Followed over SSE on the third replica, to the end.
  std::string events;
  c->Get(("/v1/jobs/" + id + "/events").c_str(), [&](const char* data, std::size_t n) {
    events.append(data, n);
    return events.find("\"status\":\"succeeded\"") == std::string::npos && events.find("\"status\":\"failed\"") == std::string::npos;
  });
  EXPECT_NE(events.find("event: status"), std::string::npos) << events;
  EXPECT_NE(events.find("\"status\":\"succeeded\""), std::string::npos) << events;
  const json rec = wait_for(*a, id, 30);
  ASSERT_EQ(rec["status"], "succeeded") << rec.dump();
  const std::string result = rec["result"]["mesh"];
  std::set<std::string> bodies;
  for (auto* cl : {a.get(), b.get(), c.get()}) {
    auto r = cl->Get(("/v1/jobs/" + id + "/result").c_str());
    ASSERT_TRUE(r && r->status == 200);
    bodies.insert(r->body);
    EXPECT_EQ(json::parse(cl->Get(("/v1/jobs/" + id).c_str())->body)["result"]["mesh"], result);
  }
  EXPECT_EQ(bodies.size(), 1u) << "every replica serves the same result";

  // Cancelled through a replica that is not running it.
  const std::string big = upload(*a, big_mesh(), "?format=ply");
  const std::string slow = submit(*a, {{"type", "decimate"}, {"input", {{"mesh", big}}}, {"params", {{"target_ratio", 0.01}}}});
  const std::string owner = wait_owner(slow);
  ASSERT_FALSE(owner.empty());
  const Replica& other = replicas_[(owner == "r0") ? 1 : 0];
  auto d = other.client()->Delete(("/v1/jobs/" + slow).c_str());
  ASSERT_TRUE(d);
  EXPECT_TRUE(d->status == 202 || d->status == 200) << d->status << " " << d->body;
  const json cancelled = wait_for(*balancer(), slow, 20);
  EXPECT_EQ(cancelled["status"], "cancelled") << cancelled.dump();
}

TEST_F(Cluster, ThreeHundredJobsThroughTheBalancerFinishExactlyOnce) {
  auto lb = balancer();
  const std::string mesh = upload(*lb, io::write_mesh(testing::icosphere(2), io::Format::Ply), "?format=ply");
  std::mutex mu;
  std::vector<std::string> ids;
  std::vector<std::thread> clients;
  for (int t = 0; t < 8; ++t)
    clients.emplace_back([&, t] {
      auto c = balancer();
      for (int i = t; i < 300; i += 8) {
        const std::string id = submit(*c, {{"type", "convert"}, {"input", {{"mesh", mesh}}}});
        std::lock_guard lock(mu);
        if (!id.empty()) ids.push_back(id);
      }
    });
  for (auto& t : clients) t.join();
  ASSERT_EQ(ids.size(), 300u);
  const auto deadline = Clock::now() + std::chrono::seconds(180);
  std::size_t done = 0;
  while (Clock::now() < deadline) {
    done = std::stoul(sql_value("SELECT COUNT(*) FROM jobs WHERE type = 'convert' AND status IN ('succeeded', 'failed', 'cancelled')"));
    if (done >= 300) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  ASSERT_EQ(done, 300u);
  std::string list;
  for (const auto& id : ids) list += (list.empty() ? "'" : ",'") + id + "'";
  EXPECT_EQ(sql_value("SELECT COUNT(*) FROM jobs WHERE id IN (" + list + ") AND status = 'succeeded' AND attempts = 1"), "300");
  // Exactly one result mesh per job, and every job's record names it.
  EXPECT_EQ(sql_value("SELECT COUNT(*) FROM meshes WHERE source_job IN (" + list + ")"), "300");
  EXPECT_EQ(sql_value("SELECT COUNT(*) FROM jobs j JOIN meshes m ON m.id = j.result_mesh WHERE j.id IN (" + list +
                      ") AND m.source_job = j.id"),
            "300");
  const auto owners = sql("SELECT owner, COUNT(*) FROM jobs WHERE id IN (" + list + ") GROUP BY owner");
  EXPECT_GE(owners.size(), 2u) << "the jobs were shared among the replicas";
  // Every one of them is seen the same through each replica.
  for (const auto& r : replicas_) {
    auto c = r.client();
    const json rec = json::parse(c->Get(("/v1/jobs/" + ids[static_cast<std::size_t>(r.port) % ids.size()]).c_str())->body);
    EXPECT_EQ(rec["status"], "succeeded");
  }
}

TEST_F(Cluster, AKilledReplicasJobFinishesElsewhereAndTheReplicaRejoins) {
  auto lb = balancer();
  const std::string big = upload(*lb, big_mesh(), "?format=ply");
  const std::string id = submit(*lb, {{"type", "decimate"}, {"input", {{"mesh", big}}}, {"params", {{"target_ratio", 0.2}}}});
  const std::string owner = wait_owner(id);
  ASSERT_FALSE(owner.empty());
  Replica& victim = replica(owner);
  victim.kill(SIGKILL);
  // Its lease runs out (2 s); another replica claims the job and finishes it.
  const json rec = wait_for(*lb, id, 120);
  ASSERT_EQ(rec["status"], "succeeded") << rec.dump();
  const std::string finisher = sql_value("SELECT owner FROM jobs WHERE id = '" + id + "'");
  EXPECT_NE(finisher, owner);
  EXPECT_EQ(sql_value("SELECT attempts FROM jobs WHERE id = '" + id + "'"), "2");
  EXPECT_EQ(sql_value("SELECT COUNT(*) FROM meshes WHERE source_job = '" + id + "'"), "1") << "one result, not two";
  auto file = lb->Get(("/v1/jobs/" + id + "/result").c_str());
  ASSERT_TRUE(file && file->status == 200);
  EXPECT_GT(file->body.size(), 1000u);

  // Restarted, it rejoins: it answers and takes jobs again.
  victim.start();
  auto h = victim.client()->Get("/healthz");
  ASSERT_TRUE(h && h->status == 200);
  EXPECT_EQ(json::parse(h->body)["replica"], owner);
  const std::string small = upload(*lb, io::write_mesh(testing::icosphere(1), io::Format::Ply), "?format=ply");
  bool took_one = false;
  for (int round = 0; round < 10 && !took_one; ++round) {
    std::vector<std::string> ids;
    for (int i = 0; i < 12; ++i) ids.push_back(submit(*lb, {{"type", "analyze"}, {"input", {{"mesh", small}}}}));
    for (const auto& j : ids) EXPECT_EQ(wait_for(*lb, j, 60)["status"], "succeeded");
    for (const auto& j : ids) took_one = took_one || sql_value("SELECT owner FROM jobs WHERE id = '" + j + "'") == owner;
  }
  EXPECT_TRUE(took_one) << owner << " ran none of the jobs after its restart";
}

TEST_F(Cluster, PostgresRestartedMidRunMakesJobsWaitAndResume) {
  auto lb = balancer();
  const std::string mesh = upload(*lb, io::write_mesh(testing::icosphere(6), io::Format::Ply), "?format=ply");
  std::vector<std::string> ids;
  for (int i = 0; i < 6; ++i)
    ids.push_back(submit(*lb, {{"type", "decimate"}, {"input", {{"mesh", mesh}}}, {"params", {{"target_ratio", 0.1}}}}));
  wait_owner(ids[0]);
  const std::string pg = (dir() / "pg").string();
  ASSERT_EQ(sh(pg_script() + " stop " + pg), 0);
  // While it is down: the store's routes answer 503 with a problem naming it; nothing fails.
  auto list = lb->Get("/v1/meshes");
  ASSERT_TRUE(list);
  EXPECT_EQ(list->status, 503) << list->body;
  EXPECT_EQ(list->get_header_value("Content-Type"), "application/problem+json");
  EXPECT_NE(list->body.find("PostgreSQL"), std::string::npos) << list->body;
  EXPECT_FALSE(list->get_header_value("Retry-After").empty());
  auto h = lb->Get("/healthz");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->status, 503);
  EXPECT_EQ(json::parse(h->body)["store"], "unreachable");
  auto live = replicas_[0].client()->Get("/healthz?live=1");  // alive all the same: no restart
  ASSERT_TRUE(live);
  EXPECT_EQ(live->status, 200);
  auto metrics = replicas_[0].client()->Get("/metrics");
  ASSERT_TRUE(metrics);
  EXPECT_EQ(metrics->status, 200);
  EXPECT_NE(metrics->body.find("facet_replica_info{replica=\"r0\",store=\"postgres\"} 1"), std::string::npos) << metrics->body;
  std::this_thread::sleep_for(std::chrono::seconds(3));  // past the lease
  ASSERT_EQ(sh(pg_script() + " start " + pg + " " + std::to_string(kPgPort)), 0);
  for (const auto& id : ids) {
    const json rec = wait_for(*lb, id, 120);
    EXPECT_EQ(rec["status"], "succeeded") << rec.dump();
    EXPECT_EQ(sql_value("SELECT COUNT(*) FROM meshes WHERE source_job = '" + id + "'"), "1") << id;
  }
  // And new work is taken as before.
  const std::string after = submit(*lb, {{"type", "analyze"}, {"input", {{"mesh", mesh}}}});
  EXPECT_EQ(wait_for(*lb, after, 60)["status"], "succeeded");
  for (const auto& r : replicas_) {
    auto hr = r.client()->Get("/healthz");
    ASSERT_TRUE(hr);
    EXPECT_EQ(hr->status, 200) << r.id;
  }
}

}  // namespace
}  // namespace facet
