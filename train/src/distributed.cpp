#include "dvlinit/train/distributed.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <thread>
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/seed.hpp"
#include "dvlinit/core/threads.hpp"
#include "shm_reduce.hpp"

namespace dvlinit::train {

namespace {

using Clock = std::chrono::steady_clock;
using c10d::Store;

constexpr auto kHeartbeatPeriod = std::chrono::seconds(1);
/// How long a heartbeat may stand still before its rank counts as gone.
constexpr auto kHeartbeatSilence = std::chrono::milliseconds(2500);

std::vector<uint8_t> bytes_of(const std::string& s) { return {s.begin(), s.end()}; }
std::string string_of(const std::vector<uint8_t>& v) { return {v.begin(), v.end()}; }

/// The message of an exception without c10's backtrace.
std::string message_of(const std::exception& e) {
  if (const auto* c = dynamic_cast<const c10::Error*>(&e)) return c->what_without_backtrace();
  return e.what();
}

/// An integer environment variable in [lo, hi]; `fallback` when unset (nullptr: required).
int env_int(const char* name, int lo, int hi, const int* fallback) {
  const char* v = std::getenv(name);
  if (!v || !*v) {
    if (fallback) return *fallback;
    throw ConfigError(std::string(name) + ": expected an integer in the environment (set by " +
                      "torchrun, or by hand with RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT)");
  }
  char* end = nullptr;
  errno = 0;
  const long x = std::strtol(v, &end, 10);
  if (errno || end == v || *end || x < lo || x > hi)
    throw ConfigError(std::string(name) + ": expected an integer in [" + std::to_string(lo) + ", " +
                      std::to_string(hi) + "], got '" + v + "'");
  return static_cast<int>(x);
}

/// The local IPv4 address of the interface that routes to host (a UDP socket connected to it
/// sends nothing): 127.0.0.1 for a loopback master, the NIC's address across nodes.
std::string local_address_towards(const std::string& host, int port) {
  addrinfo hints{}, *res = nullptr;
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  if (getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res) != 0 || !res)
    throw DistributedError("MASTER_ADDR: '" + host + "' does not resolve to an IPv4 address");
  std::string out;
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in local{};
  socklen_t len = sizeof local;
  char text[INET_ADDRSTRLEN] = {0};
  if (fd >= 0 && connect(fd, res->ai_addr, res->ai_addrlen) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&local), &len) == 0 &&
      inet_ntop(AF_INET, &local.sin_addr, text, sizeof text))
    out = text;
  if (fd >= 0) close(fd);
  freeaddrinfo(res);
  if (out.empty())
    throw DistributedError("MASTER_ADDR: no local interface routes to '" + host +
                           "'; set GLOO_SOCKET_IFNAME to the interface to use");
  return out;
}

std::string list_ranks(const std::vector<int>& ranks) {
  std::string s = ranks.size() == 1 ? "rank " : "ranks ";
  for (std::size_t i = 0; i < ranks.size(); ++i) s += (i ? ", " : "") + std::to_string(ranks[i]);
  return s;
}

/// A 64-bit hash of the bytes of some tensors (splitmix64 over 8-byte words).
std::uint64_t content_hash(const std::vector<torch::Tensor>& tensors) {
  std::uint64_t h = 0x243F6A8885A308D3ull;
  for (const auto& t : tensors) {
    const auto c = t.detach().contiguous();
    const auto* p = static_cast<const unsigned char*>(c.data_ptr());
    const std::size_t n = c.numel() * c.element_size();
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8) {
      std::uint64_t w;
      std::memcpy(&w, p + i, 8);
      h = splitmix64(h ^ w);
    }
    std::uint64_t tail = n;
    std::memcpy(&tail, p + i, n - i);
    h = splitmix64(h ^ tail);
  }
  return h;
}

/// A stop flag with a condition variable, shared with the heartbeat thread (which may outlive
/// its owner when the store hangs: then it is detached).
struct HeartbeatState {
  std::mutex m;
  std::condition_variable cv;
  bool stop = false, done = false;
};

}  // namespace

Validity DistConfig::check() const {
  if (!(timeout_s >= 1 && timeout_s <= 86400))
    return InvalidValue{"dist.timeout_s", "expected 1 to 86400 seconds"};
  if (!(bucket_mb > 0 && bucket_mb <= 1024))
    return InvalidValue{"dist.bucket_mb", "expected (0, 1024] MiB"};
  if (check_every < 0) return InvalidValue{"dist.check_every", "expected >= 0 (0: off)"};
  return std::nullopt;
}

DistEnv DistEnv::from_environment() {
  DistEnv e;
  const int one = 1;
  e.world_size = env_int("WORLD_SIZE", 1, 1 << 16, &one);
  if (e.world_size == 1) return e;
  e.rank = env_int("RANK", 0, e.world_size - 1, nullptr);
  e.local_rank = env_int("LOCAL_RANK", 0, e.world_size - 1, &e.rank);
  e.local_world_size = env_int("LOCAL_WORLD_SIZE", 1, e.world_size, &e.world_size);
  const char* addr = std::getenv("MASTER_ADDR");
  if (!addr || !*addr)
    throw ConfigError("MASTER_ADDR: expected the address of the rendezvous store (WORLD_SIZE is " +
                      std::to_string(e.world_size) + ")");
  e.master_addr = addr;
  e.master_port = env_int("MASTER_PORT", 1, 65535, nullptr);
  const char* agent = std::getenv("TORCHELASTIC_USE_AGENT_STORE");
  e.agent_store = agent && std::string(agent) == "True";
  const int zero = 0;
  e.restart_count = env_int("TORCHELASTIC_RESTART_COUNT", 0, 1 << 20, &zero);
  return e;
}

struct Distributed::Impl {
  DistEnv env;
  DistConfig cfg;
  c10::intrusive_ptr<Store> store;  ///< prefixed by the run attempt
  c10::intrusive_ptr<c10d::ProcessGroupGloo> pg;
  std::shared_ptr<HeartbeatState> heartbeat = std::make_shared<HeartbeatState>();
  std::thread heartbeat_thread;

  std::string prefix() const { return "dvlinit/" + std::to_string(env.restart_count) + "/"; }
  std::chrono::milliseconds timeout() const {
    return std::chrono::milliseconds(static_cast<int64_t>(cfg.timeout_s * 1000));
  }
  std::string where() const { return env.master_addr + ":" + std::to_string(env.master_port); }
  c10d::TCPStoreOptions store_options(bool server) const {
    c10d::TCPStoreOptions o;
    o.port = static_cast<std::uint16_t>(env.master_port);
    o.isServer = server;
    o.waitWorkers = false;
    o.timeout = timeout();
    return o;
  }

  void open_store();
  void join();
  void start_heartbeat();
  void create_group();
  std::string diagnose();
  [[noreturn]] void fail(const std::string& what, const std::exception& e);
  void wait(const c10::intrusive_ptr<c10d::Work>& work, const std::string& what);
  template <class F>
  void collective(const std::string& what, F&& launch) {
    c10::intrusive_ptr<c10d::Work> work;
    try {
      work = launch();
    } catch (const std::exception& e) {
      fail(what, e);
    }
    wait(work, what);
  }
};

void Distributed::Impl::open_store() {
  const bool server = env.rank == 0 && !env.agent_store;
  try {
    auto tcp = c10::make_intrusive<c10d::TCPStore>(env.master_addr, store_options(server));
    store = c10::make_intrusive<c10d::PrefixStore>(prefix(), tcp);
  } catch (const std::exception& e) {
    if (server)
      throw DistributedError("rank 0 could not serve the rendezvous store at " + where() + ": " +
                             message_of(e) +
                             " (is MASTER_PORT free? under torchrun every rank is a client: "
                             "TORCHELASTIC_USE_AGENT_STORE=True)");
    throw DistributedError("rank " + std::to_string(env.rank) +
                           " could not connect to the rendezvous store at " + where() + " within " +
                           std::to_string(static_cast<int>(cfg.timeout_s)) +
                           " s: " + message_of(e) +
                           (env.agent_store ? " (the torchrun agent serves it)"
                                            : " (rank 0 serves it: is rank 0 running?)"));
  }
}

void Distributed::Impl::join() {
  const std::string me = "joined/" + std::to_string(env.rank);
  store->set(me, bytes_of(std::to_string(env.world_size)));
  std::vector<std::string> keys;
  for (int r = 0; r < env.world_size; ++r) keys.push_back("joined/" + std::to_string(r));
  try {
    store->wait(keys, timeout());
  } catch (const std::exception& e) {
    std::vector<int> missing;
    for (int r = 0; r < env.world_size; ++r)
      if (!store->check({keys[r]})) missing.push_back(r);
    throw DistributedError("rank " + std::to_string(env.rank) + ": " + list_ranks(missing) +
                           " of WORLD_SIZE=" + std::to_string(env.world_size) +
                           " did not join the group at " + where() + " within " +
                           std::to_string(static_cast<int>(cfg.timeout_s)) +
                           " s (not started, failed before joining, or given another "
                           "MASTER_ADDR/MASTER_PORT)");
  }
  for (int r = 0; r < env.world_size; ++r) {
    const std::string w = string_of(store->get(keys[r]));
    if (w != std::to_string(env.world_size))
      throw DistributedError("rank " + std::to_string(r) + " was started with WORLD_SIZE=" + w +
                             ", rank " + std::to_string(env.rank) + " with " +
                             std::to_string(env.world_size));
  }
}

void Distributed::Impl::start_heartbeat() {
  auto state = heartbeat;
  const auto opts = store_options(false);
  const std::string addr = env.master_addr, key = "hb/" + std::to_string(env.rank), pre = prefix();
  heartbeat_thread = std::thread([state, opts, addr, key, pre] {
    try {
      // Its own connection: the main thread's store calls may block for the timeout.
      auto tcp = c10::make_intrusive<c10d::TCPStore>(addr, opts);
      c10d::PrefixStore s(pre, tcp);
      std::unique_lock<std::mutex> lock(state->m);
      while (!state->stop) {
        lock.unlock();
        s.add(key, 1);
        lock.lock();
        state->cv.wait_for(lock, kHeartbeatPeriod, [&] { return state->stop; });
      }
    } catch (...) {
      // The store has gone (the end of the run, or rank 0's death): nothing left to tell.
    }
    std::lock_guard<std::mutex> lock(state->m);
    state->done = true;
    state->cv.notify_all();
  });
}

void Distributed::Impl::create_group() {
  auto opts = c10d::ProcessGroupGloo::Options::create(timeout());
  const char* ifname = std::getenv("GLOO_SOCKET_IFNAME");
  const std::string local =
      ifname && *ifname ? std::string() : local_address_towards(env.master_addr, env.master_port);
  try {
    opts->devices.push_back(ifname && *ifname
                                ? c10d::ProcessGroupGloo::createDeviceForInterface(ifname)
                                : c10d::ProcessGroupGloo::createDeviceForHostname(local));
    pg = c10::make_intrusive<c10d::ProcessGroupGloo>(
        c10::make_intrusive<c10d::PrefixStore>("gloo", store), env.rank, env.world_size, opts);
  } catch (const std::exception& e) {
    fail("connecting the Gloo process group on " + (local.empty() ? std::string(ifname) : local),
         e);
  }
}

std::string Distributed::Impl::diagnose() {
  auto reported = [&] {
    std::string out;
    for (int r = 0; r < env.world_size; ++r)
      if (r != env.rank && store->check({"error/" + std::to_string(r)}))
        out += (out.empty() ? "" : "; ") + ("rank " + std::to_string(r) + " failed: ") +
               string_of(store->get("error/" + std::to_string(r)));
    return out;
  };
  auto beats = [&] {
    std::vector<int64_t> b;
    for (int r = 0; r < env.world_size; ++r) b.push_back(store->add("hb/" + std::to_string(r), 0));
    return b;
  };
  try {
    std::string out = reported();
    if (!out.empty()) return out;
    const auto before = beats();
    std::this_thread::sleep_for(kHeartbeatSilence);
    out = reported();
    if (!out.empty()) return out;
    const auto after = beats();
    std::vector<int> silent;
    for (int r = 0; r < env.world_size; ++r)
      if (r != env.rank && after[r] == before[r]) silent.push_back(r);
    if (!silent.empty())
      return list_ranks(silent) +
             " stopped responding (killed, crashed or hung: no heartbeat for " +
             std::to_string(kHeartbeatSilence.count() / 1000.0).substr(0, 3) + " s)";
    return "every other rank is alive and reported no error";
  } catch (const std::exception& e) {
    if (env.agent_store)
      return "the torchrun agent's store at " + where() + " does not answer (" + message_of(e) +
             ")";
    return "rank 0 is gone: the store it serves at " + where() + " does not answer (" +
           message_of(e) + ")";
  }
}

void Distributed::Impl::fail(const std::string& what, const std::exception& e) {
  const std::string cause = diagnose();
  throw DistributedError("distributed training failed on rank " + std::to_string(env.rank) + ": " +
                         cause + " [" + what + ": " + message_of(e) + "]");
}

void Distributed::Impl::wait(const c10::intrusive_ptr<c10d::Work>& work, const std::string& what) {
  try {
    work->wait();
  } catch (const std::exception& e) {
    fail(what, e);
  }
}

Distributed::Distributed() = default;

Distributed::Distributed(const DistEnv& env, const DistConfig& cfg) : impl_(new Impl) {
  if (const Validity bad = cfg.check()) throw ConfigError(bad->message());
  impl_->env = env;
  impl_->cfg = cfg;
  const auto t0 = Clock::now();
  impl_->open_store();
  impl_->join();
  impl_->start_heartbeat();
  impl_->create_group();
  spdlog::info("rank {} of {} joined the group at {} ({} store; Gloo; timeout {} s) in {:.1f} s",
               env.rank, env.world_size, impl_->where(),
               env.agent_store ? "the torchrun agent's"
               : env.rank == 0 ? "this rank's"
                               : "rank 0's",
               cfg.timeout_s, std::chrono::duration<double>(Clock::now() - t0).count());
}

Distributed::~Distributed() {
  if (!impl_) return;
  impl_->pg.reset();
  auto& hb = *impl_->heartbeat;
  {
    std::unique_lock<std::mutex> lock(hb.m);
    hb.stop = true;
    hb.cv.notify_all();
    // A store that hangs holds the thread up to the timeout: leave it behind then.
    hb.cv.wait_for(lock, std::chrono::seconds(2), [&] { return hb.done; });
  }
  if (impl_->heartbeat_thread.joinable()) {
    bool done;
    {
      std::lock_guard<std::mutex> lock(hb.m);
      done = hb.done;
    }
    if (done)
      impl_->heartbeat_thread.join();
    else
      impl_->heartbeat_thread.detach();
  }
}

int Distributed::rank() const { return impl_ ? impl_->env.rank : 0; }
int Distributed::size() const { return impl_ ? impl_->env.world_size : 1; }

const DistConfig& Distributed::config() const {
  static const DistConfig single;
  return impl_ ? impl_->cfg : single;
}

int Distributed::default_threads() const {
  const int cores = dvlinit::default_threads();
  return impl_ ? std::max(1, cores / impl_->env.local_world_size) : cores;
}

void Distributed::allreduce_sum(torch::Tensor& t) {
  if (!impl_) return;
  std::vector<at::Tensor> v{t};
  impl_->collective("all-reduce", [&] { return impl_->pg->allreduce(v); });
}

void Distributed::broadcast(const std::vector<torch::Tensor>& tensors, int root) {
  if (!impl_) return;
  torch::NoGradGuard no_grad;
  std::map<int, std::vector<torch::Tensor>> by_type;  // one buffer per dtype, in a fixed order
  for (const auto& t : tensors) by_type[static_cast<int>(t.scalar_type())].push_back(t);
  for (auto& [type, group] : by_type) {
    std::vector<torch::Tensor> flat_parts;
    for (const auto& t : group) flat_parts.push_back(t.detach().reshape({-1}));
    std::vector<at::Tensor> v{torch::cat(flat_parts)};
    c10d::BroadcastOptions o;
    o.rootRank = root;
    impl_->collective("broadcast", [&] { return impl_->pg->broadcast(v, o); });
    int64_t off = 0;
    for (auto& t : group) {
      t.detach().copy_(v[0].narrow(0, off, t.numel()).view(t.sizes()));
      off += t.numel();
    }
  }
}

std::string Distributed::broadcast_bytes(std::string bytes, int root) {
  if (!impl_) return bytes;
  auto n = torch::tensor({static_cast<int64_t>(bytes.size())}, torch::kInt64);
  broadcast({n}, root);
  auto data = torch::empty({n.item<int64_t>()}, torch::kUInt8);
  if (rank() == root) std::memcpy(data.data_ptr(), bytes.data(), bytes.size());
  broadcast({data}, root);
  return std::string(static_cast<const char*>(data.data_ptr()), data.numel());
}

bool Distributed::identical_on_all_ranks(const std::vector<torch::Tensor>& tensors) {
  if (!impl_) return true;
  const auto h = static_cast<int64_t>(content_hash(tensors));
  std::vector<at::Tensor> lo{torch::tensor({h}, torch::kInt64)}, hi{lo[0].clone()};
  c10d::AllreduceOptions omin, omax;
  omin.reduceOp = c10d::ReduceOp::MIN;
  omax.reduceOp = c10d::ReduceOp::MAX;
  impl_->collective("weight check", [&] { return impl_->pg->allreduce(lo, omin); });
  impl_->collective("weight check", [&] { return impl_->pg->allreduce(hi, omax); });
  return lo[0].item<int64_t>() == hi[0].item<int64_t>();
}

void Distributed::agree(const std::function<void()>& body) {
  if (!impl_) return body();
  std::exception_ptr error;
  try {
    body();
  } catch (const std::exception& e) {
    error = std::current_exception();
    report_failure(message_of(e));
  }
  auto failed = torch::zeros({size()}, torch::kInt64);
  if (error) failed[rank()] = 1;
  allreduce_sum(failed);
  if (error) std::rethrow_exception(error);
  for (int r = 0; r < size(); ++r)
    if (failed[r].item<int64_t>())
      throw DistributedError("rank " + std::to_string(r) + " failed: " +
                             string_of(impl_->store->get("error/" + std::to_string(r))));
}

void Distributed::report_failure(const std::string& message) noexcept {
  if (!impl_ || !impl_->store) return;
  try {
    impl_->store->set("error/" + std::to_string(rank()), bytes_of(message));
  } catch (...) {
  }
}

std::unique_ptr<Distributed> join_from_environment(const DistConfig& cfg) {
  const DistEnv env = DistEnv::from_environment();
  if (env.world_size == 1) return nullptr;
  spdlog::set_pattern("[%Y-%m-%d %H:%M:%S.%e] [dvlinit rank " + std::to_string(env.rank) +
                      "] [%^%l%$] %v");
  if (env.rank > 0) spdlog::set_level(spdlog::level::warn);
  return std::make_unique<Distributed>(env, cfg);
}

// -- GradientReducer -----------------------------------------------------------------------

struct GradientReducer::Impl {
  Distributed::Impl* d = nullptr;  ///< null: a single process
  std::vector<torch::Tensor> params;
  struct Bucket {
    torch::Tensor in;   ///< the hooks write the scaled gradients here (in the segment with shm)
    torch::Tensor out;  ///< the sum over ranks (with Gloo the same tensor as in)
    std::vector<std::size_t> members;
    int pending = 0;
    c10::intrusive_ptr<c10d::Work> work;
  };
  std::vector<Bucket> buckets;
  std::vector<std::size_t> bucket_of;
  std::vector<int64_t> offset_of;
  std::vector<char> arrived;
  std::vector<unsigned> hooks;
  std::unique_ptr<ShmReduce> shm;  ///< every rank on one machine: the all-reduce by shared memory
  std::size_t next = 0;            ///< the first bucket not launched yet
  torch::Tensor share = torch::scalar_tensor(1.0f);
  bool in_step = false, overlap = true;
  double wait_s = 0.0;

  torch::Tensor view_of(const torch::Tensor& flat, std::size_t i) {
    return flat.narrow(0, offset_of[i], params[i].numel()).view(params[i].sizes());
  }
  /// Launches, in bucket order, every bucket that is full and has none unlaunched before it.
  void launch_ready() {
    while (next < buckets.size() && buckets[next].pending == 0) {
      if (shm) {
        shm->queue(next, buckets[next].out.data_ptr<float>());
      } else {
        std::vector<at::Tensor> v{buckets[next].in};
        buckets[next].work = d->pg->allreduce(v);
      }
      ++next;
    }
  }
  torch::Tensor on_gradient(std::size_t i, const torch::Tensor& g) {
    if (!in_step) return g;
    auto view = view_of(buckets[bucket_of[i]].in, i);
    at::mul_out(view, g, share);
    arrived[i] = 1;
    if (--buckets[bucket_of[i]].pending == 0) launch_ready();
    return view;  // kept by autograd as the parameter's grad (with Gloo the sums land in it)
  }
  void open_shared_memory(const std::vector<int64_t>& sizes);
};

/// The segment of ShmReduce when every rank can map it, agreed on by all ranks (otherwise Gloo).
void GradientReducer::Impl::open_shared_memory(const std::vector<int64_t>& sizes) {
  std::string why;
  try {
    shm = ShmReduce::open(*d->store, d->env.rank, d->env.world_size, sizes, d->timeout(), &why);
  } catch (const std::exception& e) {
    shm.reset();
    why = message_of(e);
  }
  auto failed = torch::tensor({shm ? 0.0 : 1.0}, torch::kFloat64);
  std::vector<at::Tensor> v{failed};
  d->collective("shared-memory set-up", [&] { return d->pg->allreduce(v); });
  if (shm && d->env.rank == 0) shm->unlink();  // every rank has it open (or never will)
  if (failed.item<double>() > 0) {
    if (shm) why = "another rank could not map it";
    shm.reset();
    spdlog::info("gradient all-reduce through Gloo (shared memory not used: {})", why);
    return;
  }
  for (std::size_t b = 0; b < buckets.size(); ++b)
    buckets[b].in = torch::from_blob(shm->slot(b), {sizes[b]}, torch::kFloat32);
}

GradientReducer::GradientReducer(Distributed& dist, std::vector<torch::Tensor> params)
    : impl_(new Impl) {
  if (!dist.impl_) return;
  auto& m = *impl_;
  m.d = dist.impl_.get();
  m.overlap = dist.config().overlap;
  for (auto& p : params)
    if (p.requires_grad()) {
      if (p.scalar_type() != torch::kFloat32)
        throw std::invalid_argument("GradientReducer: expected float32 parameters");
      m.params.push_back(p);
    }
  const auto cap = static_cast<int64_t>(dist.config().bucket_mb * (1 << 20) / sizeof(float));
  m.bucket_of.resize(m.params.size());
  m.offset_of.resize(m.params.size());
  m.arrived.assign(m.params.size(), 0);
  std::vector<int64_t> sizes;
  for (std::size_t k = m.params.size(); k-- > 0;) {  // reverse order: about backward's
    if (m.buckets.empty() || (sizes.back() > 0 && sizes.back() + m.params[k].numel() > cap)) {
      m.buckets.emplace_back();
      sizes.push_back(0);
    }
    m.bucket_of[k] = m.buckets.size() - 1;
    m.offset_of[k] = sizes.back();
    sizes.back() += m.params[k].numel();
    m.buckets.back().members.push_back(k);
  }
  for (std::size_t b = 0; b < m.buckets.size(); ++b)
    m.buckets[b].in = m.buckets[b].out = torch::zeros({sizes[b]}, torch::kFloat32);
  if (dist.config().shared_memory) m.open_shared_memory(sizes);
  if (m.overlap)
    for (std::size_t i = 0; i < m.params.size(); ++i)
      m.hooks.push_back(m.params[i].register_hook(
          [impl = impl_.get(), i](const torch::Tensor& g) { return impl->on_gradient(i, g); }));
  spdlog::info("gradient all-reduce: {} parameters in {} buckets of up to {} MiB, {}, {}",
               m.params.size(), m.buckets.size(), dist.config().bucket_mb,
               m.overlap ? "launched from autograd hooks during the backward pass"
                         : "after the backward pass",
               m.shm ? "through shared memory (every rank on this machine)" : "through Gloo");
}

GradientReducer::~GradientReducer() {
  for (std::size_t i = 0; i < impl_->hooks.size(); ++i)
    impl_->params[i].remove_hook(impl_->hooks[i]);
}

void GradientReducer::begin_step(double share) {
  auto& m = *impl_;
  if (!m.d) return;
  m.share = torch::scalar_tensor(static_cast<float>(share));
  if (m.shm) m.shm->begin_step();
  std::fill(m.arrived.begin(), m.arrived.end(), 0);
  for (auto& b : m.buckets) {
    b.pending = static_cast<int>(b.members.size());
    b.work.reset();
  }
  m.next = 0;
  m.in_step = true;
}

torch::Tensor GradientReducer::finish_step(const torch::Tensor& control) {
  auto& m = *impl_;
  if (!m.d) return control;
  const auto t0 = Clock::now();
  torch::NoGradGuard no_grad;
  // What the hooks did not deliver: every gradient without overlap; zeros for a parameter that
  // got none on this rank (another rank may have given it one).
  for (std::size_t b = m.next; b < m.buckets.size(); ++b) {
    for (std::size_t i : m.buckets[b].members) {
      if (m.arrived[i]) continue;
      auto view = m.view_of(m.buckets[b].in, i);
      const auto& g = m.params[i].grad();
      if (g.defined()) {
        at::mul_out(view, g, m.share);
        m.arrived[i] = 1;
      } else {
        view.zero_();
      }
    }
    m.buckets[b].pending = 0;
  }
  std::vector<at::Tensor> ctl{torch::cat(
      {control.to(torch::kFloat64).reshape({-1}),
       torch::from_blob(m.arrived.data(), {static_cast<int64_t>(m.arrived.size())}, torch::kInt8)
           .to(torch::kFloat64)})};
  try {
    m.launch_ready();
  } catch (const std::exception& e) {
    m.d->fail("gradient all-reduce", e);
  }
  if (m.shm) {
    try {
      m.shm->wait_all();
    } catch (const std::exception& e) {
      m.d->fail("gradient all-reduce (shared memory)", e);
    }
  } else {
    for (auto& b : m.buckets) m.d->wait(b.work, "gradient all-reduce");
  }
  m.d->collective("gradient all-reduce", [&] { return m.d->pg->allreduce(ctl); });
  const double* given = ctl[0].data_ptr<double>() + control.numel();
  for (std::size_t i = 0; i < m.params.size(); ++i) {
    auto& p = m.params[i];
    if (given[i] == 0) {
      p.mutable_grad() = torch::Tensor();  // no rank had a gradient: as a single process
      continue;
    }
    auto view = m.view_of(m.buckets[m.bucket_of[i]].out, i);
    if (!p.grad().defined() || m.shm)  // with shm the hooks' grad is this rank's own slot
      p.mutable_grad() = view;
    else if (p.grad().data_ptr() != view.data_ptr())
      p.mutable_grad().copy_(view);  // autograd kept a copy of the hook's tensor
  }
  m.in_step = false;
  m.wait_s += std::chrono::duration<double>(Clock::now() - t0).count();
  return ctl[0].narrow(0, 0, control.numel()).view(control.sizes());
}

double GradientReducer::take_wait_seconds() {
  const double s = impl_->wait_s;
  impl_->wait_s = 0.0;
  return s;
}

}  // namespace dvlinit::train
