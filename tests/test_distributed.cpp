// Data-parallel training, with processes on loopback: 2 ranks x batch 16 follow the
// loss curve of 1 rank x batch 32 (torchrun with 2 processes, and as 2 "nodes"); the weights are
// bit-identical on every rank after every step; a run stopped by SIGTERM on one rank and resumed
// ends bit for bit as the uninterrupted one; a rank that dies, or never connects, ends the other
// with a non-zero exit and a message naming it, the last checkpoint intact.
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <thread>

#include "dvlinit/models/metadata.hpp"
#include "model_files.hpp"
#include "test_helpers.hpp"

extern char** environ;

using namespace dvlinit;
using Catch::Matchers::Contains;

namespace {

const std::string kPython = "/usr/bin/python3";

/// A TCP socket bound to a free port of `address` (port 0), and that port.
std::pair<int, int> bound_socket(std::uint32_t address) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(address);
  socklen_t len = sizeof a;
  REQUIRE(bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
  REQUIRE(getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0);
  return {fd, ntohs(a.sin_port)};
}

/// A TCP port that was free a moment ago (bound on loopback, then released).
int free_port() {
  const auto [fd, port] = bound_socket(INADDR_LOOPBACK);
  close(fd);
  return port;
}

/// A child process with its stdout and stderr in a log file; killed when the test ends.
struct Proc {
  pid_t pid = -1;
  std::filesystem::path log;
  int status = -1;
  Proc() = default;
  Proc(const Proc&) = delete;
  Proc& operator=(const Proc&) = delete;
  ~Proc() {
    if (pid > 0 && status < 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
  std::string output() const { return test::read_file(log); }
  /// The exit code (128 + signal when killed), or -1 after killing it at the deadline.
  int wait(double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (status < 0) {
      int st = 0;
      if (waitpid(pid, &st, WNOHANG) == pid) {
        status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        break;
      }
      if (std::chrono::steady_clock::now() > end) {
        kill(pid, SIGKILL);
        waitpid(pid, nullptr, 0);
        status = 999;
        return -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return status;
  }
};

/// Starts argv with the current environment plus env, output to log.
void spawn(Proc& p, const std::vector<std::string>& argv,
           const std::map<std::string, std::string>& env, const std::filesystem::path& log) {
  std::vector<std::string> envs;
  for (char** e = environ; *e; ++e) {
    const std::string kv = *e;
    if (!env.count(kv.substr(0, kv.find('=')))) envs.push_back(kv);
  }
  for (const auto& [k, v] : env) envs.push_back(k + "=" + v);
  std::vector<char*> cargv, cenv;
  for (const auto& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
  for (const auto& e : envs) cenv.push_back(const_cast<char*>(e.c_str()));
  cargv.push_back(nullptr);
  cenv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  p.log = log;
  REQUIRE(posix_spawn(&p.pid, cargv[0], &fa, nullptr, cargv.data(), cenv.data()) == 0);
  posix_spawn_file_actions_destroy(&fa);
}

/// A tiny pack of 3 simulated vehicles (trajectory 4 for validation): 60 training windows.
std::string tiny_pack(const std::filesystem::path& dir, const std::string& kind) {
  const std::string d = dir.string();
  if (!std::filesystem::exists(dir / "fleet"))
    REQUIRE(test::run(test::tool("dvl_simulate") + " --fleet 4 --seed 9 --duration-s 120 --out " +
                      d + "/fleet") == 0);
  const std::string pack = d + "/" + kind + ".h5";
  REQUIRE(test::run(test::tool("dvl_pack") + " --kind " + kind + " --data " + d +
                    "/fleet --trajectories 1,3,4 --draws-per-trajectory 3 --stride-s 10 "
                    "--exclude-etcs '' --out " +
                    pack) == 0);
  return pack;
}

std::vector<std::string> split(const std::string& s, const std::string& args) {
  std::vector<std::string> v{s};
  std::istringstream in(args);
  for (std::string a; in >> a;) v.push_back(a);
  return v;
}

/// Starts `world` ranks by hand (RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT: rank 0 serves the
/// store) of tool with args_of(rank); rank r's output goes to log_stem.r<r>.log.
void start_ranks(std::vector<Proc>& ranks, const std::string& tool,
                 const std::function<std::string(int)>& args_of, int port,
                 const std::filesystem::path& log_stem) {
  for (std::size_t r = 0; r < ranks.size(); ++r)
    spawn(ranks[r], split(test::tool(tool), args_of(static_cast<int>(r))),
          {{"RANK", std::to_string(r)},
           {"WORLD_SIZE", std::to_string(ranks.size())},
           {"MASTER_ADDR", "127.0.0.1"},
           {"MASTER_PORT", std::to_string(port)},
           {"OMP_NUM_THREADS", "1"}},
          log_stem.string() + ".r" + std::to_string(r) + ".log");
}

/// The same with the same args on every rank.
void start_ranks(std::vector<Proc>& ranks, const std::string& tool, const std::string& args,
                 int port, const std::filesystem::path& log_stem) {
  start_ranks(
      ranks, tool, [&](int) { return args; }, port, log_stem);
}

/// The rows of a metrics.csv by column name.
std::vector<std::map<std::string, double>> metrics(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::string line;
  std::vector<std::string> head;
  std::vector<std::map<std::string, double>> rows;
  for (bool first = true; std::getline(in, line); first = false) {
    std::istringstream cells(line);
    std::vector<std::string> v;
    for (std::string c; std::getline(cells, c, ',');) v.push_back(c);
    if (first) {
      head = v;
      continue;
    }
    REQUIRE(v.size() == head.size());
    rows.emplace_back();
    for (std::size_t i = 0; i < v.size(); ++i) rows.back()[head[i]] = std::stod(v[i]);
  }
  return rows;
}

using test::checkpoint_epoch;

/// The equivalence test's SGD learning rate: the loss falls by well over 5 % in 3 epochs.
const std::string kSgdLr = "0.5";

bool have_torchrun() { return test::run(kPython + " -c 'import torch.distributed.run'") == 0; }

}  // namespace

TEST_CASE(
    "2 ranks x batch 16 follow the loss curve of 1 rank x batch 32, with bit-identical weights on "
    "every rank after every step (torchrun, 2 processes and 2 nodes)",
    "[distributed][equivalence]") {
  DVLINIT_NEEDS(have_torchrun(), kPython << " cannot import torch.distributed.run (python3-torch)");
  test::TempDir dir;
  const std::string d = dir.path.string(), pack = tiny_pack(dir.path, "dcnet");
  // DCNet without dropout has no per-sample randomness and no BatchNorm: one process with the
  // global batch computes the same function, so only the order of float sums differs.
  // Plain SGD, not Adam: Adam's step does not change when every gradient is scaled by the same
  // factor, so gradients averaged with a wrong 1/world would pass; SGD's step is the gradient
  // times lr, large enough here that such an error moves the curve far beyond the tolerance.
  // No clipping and no weight decay, which would also hide a scale.
  const std::string args = "--data " + pack + " --epochs 3 --val-trajectories 4 --threads 1 " +
                           "--arch-dropout 0 --patience 10 --dist-timeout-s 30 " +
                           "--optimizer sgd --lr " + kSgdLr + " --clip-norm 0 --weight-decay 0";
  std::string out;
  REQUIRE(test::run(test::tool("train_dcnet") + " " + args + " --batch-size 32 --out " + d + "/one",
                    &out) == 0);
  const std::string run = kPython + " -m torch.distributed.run --no_python -r 1 -t 1 ";
  const std::string ddp =
      " " + test::tool("train_dcnet") + " " + args + " --batch-size 16 --dist-check-every 1 --out ";
  // One node with 2 processes (torchrun's agent serves the store).
  REQUIRE(test::run("OMP_NUM_THREADS=1 timeout 90 " + run + "--nproc_per_node 2 --master_port " +
                        std::to_string(free_port()) + " --log_dir " + d + "/logs2" + ddp + d +
                        "/two",
                    &out) == 0);
  INFO(out);
  // 60 windows at a global batch of 32: 2 steps per epoch, each checked on both ranks.
  CHECK_THAT(out, Contains("the weights were bit-identical on all 2 ranks at 6 checks"));
  // Two "nodes" of one process each (--nnodes 2 --node_rank N), as across machines: the
  // gradients through Gloo (one node's ranks share memory for them, ShmReduce).
  const int port = free_port();
  Proc nodes[2];
  for (int n = 0; n < 2; ++n)
    spawn(nodes[n],
          split(kPython, "-m torch.distributed.run --no_python -r 1 -t 1 --nnodes 2 --node_rank " +
                             std::to_string(n) +
                             " --nproc_per_node 1 --master_addr 127.0.0.1 --master_port " +
                             std::to_string(port) + " --log_dir " + d + "/logsn" +
                             std::to_string(n) + ddp + d + "/nodes --dist-shared-memory=false"),
          {{"OMP_NUM_THREADS", "1"}}, dir.path / ("node" + std::to_string(n) + ".log"));
  for (auto& n : nodes) {
    INFO(n.output());
    REQUIRE(n.wait(90) == 0);
  }

  const auto one = metrics(dir.path / "one" / "metrics.csv");
  const auto two = metrics(dir.path / "two" / "metrics.csv");
  const auto nodes_m = metrics(dir.path / "nodes" / "metrics.csv");
  REQUIRE(one.size() == 3);
  REQUIRE(two.size() == 3);
  REQUIRE(nodes_m.size() == 3);
  for (std::size_t e = 0; e < one.size(); ++e) {
    INFO("epoch " << e + 1);
    CHECK(one[e].at("world_size") == 1);
    CHECK(two[e].at("world_size") == 2);
    CHECK(two[e].at("allreduce_share") >= 0);
    for (const char* k : {"train_loss", "val_loss", "rmse_mps", "mae_kx_pct"}) {
      INFO(k << ": 1 rank " << one[e].at(k) << ", 2 ranks " << two[e].at(k));
      CHECK(two[e].at(k) == Approx(one[e].at(k)).epsilon(1e-5));
      // The same 2-rank sums (a + b) by shared memory or by Gloo: the same numbers.
      CHECK(nodes_m[e].at(k) == two[e].at(k));
    }
  }
  // The loss moved: the curve compared is a curve.
  CHECK(one[2].at("train_loss") < 0.95 * one[0].at("train_loss"));
  const auto a = test::model_tensors(dir.path / "one" / "dcnet.pt"),
             b = test::model_tensors(dir.path / "two" / "dcnet.pt");
  REQUIRE(a.size() == b.size());
  for (const auto& [name, t] : a) {
    INFO(name << ": max difference " << test::max_difference(t, b.at(name)));
    CHECK(test::all_close(t, b.at(name), 1e-4, 1e-6));
  }
  const auto meta = test::model_metadata(dir.path / "two" / "dcnet.pt", models::kKindDCNet);
  CHECK(meta.at("training").at("world_size") == 2);
}

TEST_CASE(
    "2 ranks: SIGTERM to one rank stops both after the same step; --resume on 2 ranks ends bit "
    "for bit as the uninterrupted run",
    "[distributed][resume]") {
  test::TempDir dir;
  const std::string d = dir.path.string(), pack = tiny_pack(dir.path, "resalign");
  // ResAlignNet with BatchNorm: each rank's batch statistics, rank 0's running statistics.
  auto args = [&](const std::string& out) {
    return "--data " + pack + " --out " + d + "/" + out +
           " --epochs 6 --batch-size 2 --val-trajectories 4 --threads 1 --arch-base-channels 8 "
           "--patience 10 --dist-timeout-s 30 --dist-check-every 5";
  };
  std::vector<Proc> ref(2);
  start_ranks(ref, "train_resalign", args("ref"), free_port(), dir.path / "ref");
  for (auto& p : ref) {
    INFO(p.output());
    REQUIRE(p.wait(120) == 0);
  }
  CHECK_THAT(ref[0].output(), Contains("bit-identical on all 2 ranks"));
  // Interrupted: SIGTERM to rank 0 alone, once epoch 2 is under way.
  std::vector<Proc> cut(2);
  start_ranks(cut, "train_resalign", args("cut"), free_port(), dir.path / "cut");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (cut[0].output().find("epoch 2/6") == std::string::npos &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  kill(cut[0].pid, SIGTERM);
  for (auto& p : cut) {
    INFO(p.output());
    CHECK(p.wait(60) == 128 + SIGTERM);  // both: the other rank stops with it
  }
  CHECK_THAT(cut[0].output(), Contains("checkpoint saved"));
  std::vector<Proc> resumed(2);
  start_ranks(resumed, "train_resalign", args("cut") + " --resume " + d + "/cut", free_port(),
              dir.path / "resumed");
  for (auto& p : resumed) {
    INFO(p.output());
    REQUIRE(p.wait(120) == 0);
  }
  CHECK_THAT(resumed[0].output(), Contains("resumed"));
  const auto a = test::model_tensors(dir.path / "ref" / "resalignnet.pt"),
             b = test::model_tensors(dir.path / "cut" / "resalignnet.pt");
  REQUIRE(a.size() == b.size());
  for (const auto& [name, t] : a) {
    INFO(name);
    CHECK(test::max_difference(t, b.at(name)) == 0.0);  // bit for bit (float32 widens exactly)
  }
  const auto ma = metrics(dir.path / "ref" / "metrics.csv"),
             mb = metrics(dir.path / "cut" / "metrics.csv");
  REQUIRE(ma.size() == mb.size());
  for (std::size_t e = 0; e < ma.size(); ++e)
    CHECK(ma[e].at("train_loss") == mb[e].at("train_loss"));
  // Another world size is another global batch: refused, naming it.
  std::string out;
  CHECK(test::run(test::tool("train_resalign") + " " + args("cut") + " --resume " + d + "/cut",
                  &out) != 0);
  CHECK_THAT(out, Contains("world_size"));
}

TEST_CASE(
    "a rank that dies or never connects ends the run with an error naming it; the last "
    "checkpoint stays intact",
    "[distributed][failure]") {
  test::TempDir dir;
  const std::string d = dir.path.string(), pack = tiny_pack(dir.path, "resalign");
  auto args = [&](const std::string& out, int timeout_s) {
    return "--data " + pack + " --out " + d + "/" + out +
           " --epochs 1000 --patience 1000 --batch-size 4 --val-trajectories 4 --threads 1 "
           "--arch-base-channels 8 --dist-timeout-s " +
           std::to_string(timeout_s);
  };
  const int timeout_s = 20;
  for (int victim : {1, 0}) {
    const int survivor = 1 - victim;
    // Rank 1 with the gradients in shared memory, rank 0 (the store's server) with Gloo.
    const std::string transport = victim == 1 ? "" : " --dist-shared-memory=false";
    INFO("rank " << victim << " killed" << transport);
    const std::string out = "run" + std::to_string(victim);
    const auto ck = dir.path / out / "checkpoint.pt";
    std::vector<Proc> ranks(2);
    start_ranks(ranks, "train_resalign", args(out, timeout_s) + transport, free_port(),
                dir.path / out);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
    while (!std::filesystem::exists(ck) && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    REQUIRE(std::filesystem::exists(ck));
    kill(ranks[victim].pid, SIGKILL);
    CHECK(ranks[victim].wait(10) == 128 + SIGKILL);
    // It dies at once; the other notices at its next collective, well within the timeout.
    const int rc = ranks[survivor].wait(timeout_s + 10);
    const std::string log = ranks[survivor].output();
    INFO(log);
    CHECK(rc == 1);
    CHECK_THAT(log, Contains("distributed training failed on rank " + std::to_string(survivor)) &&
                        Contains("rank " + std::to_string(victim)));
    // Rank 0 writes it atomically: it loads, and holds at least the first epoch.
    CHECK(checkpoint_epoch(ck) >= 1);
    CHECK_FALSE(std::filesystem::exists(dir.path / out / "resalignnet.pt"));
  }
  // Rank 1 never starts: rank 0 gives up after the timeout, naming it.
  Proc alone;
  spawn(alone, split(test::tool("train_resalign"), args("alone", 2)),
        {{"RANK", "0"},
         {"WORLD_SIZE", "2"},
         {"MASTER_ADDR", "127.0.0.1"},
         {"MASTER_PORT", std::to_string(free_port())}},
        dir.path / "alone.log");
  const int rc = alone.wait(30);
  INFO(alone.output());
  CHECK(rc == 1);
  CHECK_THAT(alone.output(), Contains("rank 1 of WORLD_SIZE=2 did not join"));
  // The launcher's environment is checked.
  std::string out;
  CHECK(test::run("RANK=2 WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=1 " +
                      test::tool("train_resalign") + " " + args("bad", 2),
                  &out) == 1);
  CHECK_THAT(out, Contains("RANK: expected an integer in [0, 1], got '2'"));
  CHECK(test::run("env -u MASTER_ADDR RANK=0 WORLD_SIZE=2 MASTER_PORT=1 " +
                      test::tool("train_resalign") + " " + args("bad", 2),
                  &out) == 1);
  CHECK_THAT(out, Contains("MASTER_ADDR: expected the address"));
}

namespace {

/// The arguments of the fault runs: long enough that only the fault ends them.
std::string fault_args(const std::string& pack, const std::string& out, int timeout_s) {
  return "--data " + pack + " --out " + out +
         " --epochs 1000 --patience 1000 --batch-size 4 --val-trajectories 4 --threads 1 "
         "--arch-base-channels 8 --dist-timeout-s " +
         std::to_string(timeout_s);
}

/// A checkpoint an earlier run left in the output folder out: its bytes, which a run that fails
/// before its first epoch ends must leave as they were.
std::string earlier_checkpoint(const std::filesystem::path& out) {
  std::filesystem::create_directories(out);
  const std::string bytes = "an earlier run's checkpoint\n";
  std::ofstream(out / "checkpoint.pt", std::ios::binary) << bytes;
  return bytes;
}

/// Waits until file exists (90 s at most).
bool wait_for(const std::filesystem::path& file) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (!std::filesystem::exists(file) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return std::filesystem::exists(file);
}

/// Seconds since t0.
double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

TEST_CASE(
    "every rank failure ends the run non-zero within --dist-timeout-s + 60 s, naming the rank "
    "and what happened; the last checkpoint stays intact",
    "[distributed][faults]") {
  test::TempDir dir;
  const std::string d = dir.path.string(), pack = tiny_pack(dir.path, "resalign");
  const int timeout_s = 15;
  const double limit_s = timeout_s + 60;

  SECTION("a rank stopped by SIGSTOP") {
    const auto ck = dir.path / "stop" / "checkpoint.pt";
    std::vector<Proc> ranks(2);
    start_ranks(ranks, "train_resalign", fault_args(pack, d + "/stop", timeout_s), free_port(),
                dir.path / "stop");
    REQUIRE(wait_for(ck));
    const auto t0 = std::chrono::steady_clock::now();
    kill(ranks[1].pid, SIGSTOP);
    const int rc = ranks[0].wait(limit_s);
    const std::string log = ranks[0].output();
    INFO(log);
    CHECK(rc == 1);
    CHECK(since(t0) <= limit_s);
    CHECK_THAT(log, Contains("distributed training failed on rank 0") && Contains("rank 1"));
    CHECK(checkpoint_epoch(ck) >= 1);
    kill(ranks[1].pid, SIGKILL);  // the stopped one (the destructor would wait for it)
  }

  SECTION("a NaN loss on one rank") {
    // Rank 1 reads a copy of the pack whose inputs are 1e30: finite in float32, but their
    // squares are not, so its loss is inf at the first step (DCNet on the calibrated velocity).
    // h5py's rewrite no longer matches dvl_pack's digest: --no-verify on that rank.
    DVLINIT_NEEDS(test::run(kPython + " -c 'import h5py'") == 0, kPython << " has no h5py");
    const std::string dpack = tiny_pack(dir.path, "dcnet"), bad = d + "/nan.h5";
    REQUIRE(test::run(kPython + " -c \"import h5py, shutil; shutil.copy('" + dpack + "', '" + bad +
                      "'); f = h5py.File('" + bad +
                      "', 'r+'); x = f['inputs']; x[...] = x[...] * 1e30; f.close()\"") == 0);
    const std::string earlier = earlier_checkpoint(dir.path / "nan");
    std::vector<Proc> ranks(2);
    const std::string common = " --out " + d +
                               "/nan --epochs 3 --batch-size 4 "
                               "--val-trajectories 4 --threads 1 --arch-objective velocity "
                               "--arch-uncertainty=false --normalize=false --dist-timeout-s " +
                               std::to_string(timeout_s);
    start_ranks(
        ranks, "train_dcnet",
        [&](int r) { return "--data " + (r == 1 ? bad + " --no-verify" : dpack) + common; },
        free_port(), dir.path / "nan");
    for (int r = 0; r < 2; ++r) {
      const int rc = ranks[r].wait(limit_s);
      INFO("rank " << r << ": " << ranks[r].output());
      CHECK(rc == 1);
      CHECK_THAT(ranks[r].output(), Contains("training diverged"));
    }
    CHECK_THAT(ranks[1].output(), Contains("on rank 1"));
    CHECK_THAT(ranks[0].output(), Contains("not finite on 1 other rank(s)"));
    CHECK(test::read_file(dir.path / "nan" / "checkpoint.pt") == earlier);
  }

  SECTION("a rank whose data fails to load") {
    const std::string earlier = earlier_checkpoint(dir.path / "load");
    std::vector<Proc> ranks(2);
    start_ranks(
        ranks, "train_resalign",
        [&](int r) {
          return fault_args(r == 1 ? d + "/missing.h5" : pack, d + "/load", timeout_s);
        },
        free_port(), dir.path / "load");
    const auto t0 = std::chrono::steady_clock::now();
    for (int r = 0; r < 2; ++r) {
      const int rc = ranks[r].wait(limit_s);
      INFO("rank " << r << ": " << ranks[r].output());
      CHECK(rc == 1);
    }
    CHECK(since(t0) <= limit_s);
    CHECK_THAT(ranks[1].output(), Contains("missing.h5"));
    CHECK_THAT(ranks[0].output(), Contains("rank 1") && Contains("missing.h5"));
    CHECK(test::read_file(dir.path / "load" / "checkpoint.pt") == earlier);
  }

  SECTION("the master port already taken") {
    // Another program listens on the port: rank 0 cannot serve the store there.
    const auto [fd, port] = bound_socket(INADDR_ANY);
    REQUIRE(listen(fd, 4) == 0);
    const std::string earlier = earlier_checkpoint(dir.path / "port");
    std::vector<Proc> ranks(2);
    start_ranks(ranks, "train_resalign", fault_args(pack, d + "/port", timeout_s), port,
                dir.path / "port");
    const auto t0 = std::chrono::steady_clock::now();
    const int rc0 = ranks[0].wait(limit_s);
    INFO("rank 0: " << ranks[0].output());
    CHECK(rc0 == 1);
    CHECK(since(t0) <= limit_s);
    // It says it could not serve the store there: not a timeout connecting to whatever listens.
    CHECK_THAT(ranks[0].output(),
               Contains("rank 0 could not serve the rendezvous store at 127.0.0.1:" +
                        std::to_string(port)) &&
                   Contains("is MASTER_PORT free?"));
    const int rc1 = ranks[1].wait(limit_s);
    INFO("rank 1: " << ranks[1].output());
    CHECK(rc1 != 0);
    CHECK(rc1 < 128);
    CHECK(test::read_file(dir.path / "port" / "checkpoint.pt") == earlier);
    close(fd);
  }
}

TEST_CASE("an uneven split of a global batch trains as one process does", "[distributed][uneven]") {
  // 45 windows a epoch at a global batch of 32: a step of 32 (16 + 16), then one of 13 (7 + 6):
  // each rank's gradient weighted by its part, as one process with the whole batch.
  test::TempDir dir;
  const std::string d = dir.path.string(), pack = tiny_pack(dir.path, "dcnet");
  const std::string args = "--data " + pack + " --epochs 3 --val-trajectories 4 --threads 1 " +
                           "--arch-dropout 0 --patience 10 --dist-timeout-s 30 " +
                           "--max-epoch-fraction 0.75 --optimizer sgd --lr " + kSgdLr +
                           " --clip-norm 0 --weight-decay 0";
  std::string out;
  REQUIRE(test::run(test::tool("train_dcnet") + " " + args + " --batch-size 32 --out " + d + "/one",
                    &out) == 0);
  std::vector<Proc> ranks(2);
  start_ranks(ranks, "train_dcnet", args + " --batch-size 16 --out " + d + "/two", free_port(),
              dir.path / "two");
  for (auto& p : ranks) {
    INFO(p.output());
    REQUIRE(p.wait(120) == 0);
  }
  const auto one = metrics(dir.path / "one" / "metrics.csv");
  const auto two = metrics(dir.path / "two" / "metrics.csv");
  REQUIRE(one.size() == 3);
  REQUIRE(two.size() == 3);
  for (std::size_t e = 0; e < one.size(); ++e)
    for (const char* k : {"train_loss", "val_loss"}) {
      INFO("epoch " << e + 1 << " " << k << ": 1 rank " << one[e].at(k) << ", 2 ranks "
                    << two[e].at(k));
      CHECK(two[e].at(k) == Approx(one[e].at(k)).epsilon(1e-5));
    }
}
