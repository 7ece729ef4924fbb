#include "shm_reduce.hpp"

#include <fcntl.h>
#include <linux/futex.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <torch/csrc/distributed/c10d/Store.hpp>

namespace dvlinit::train {

namespace {

constexpr int kMaxRanks = 64;
constexpr std::size_t kPage = 4096;
constexpr int64_t kAlign = 16;  // floats: every bucket starts on a cache line

std::size_t round_up(std::size_t n, std::size_t to) { return (n + to - 1) / to * to; }

/// Per bucket, in its own cache lines: how many (rank, step) posted gradients and sums.
struct alignas(64) Sync {
  std::atomic<std::uint32_t> ready{0};
  char pad[60];
  std::atomic<std::uint32_t> reduced{0};
  char pad2[60];
};

void futex_wake(std::atomic<std::uint32_t>& c) {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&c), FUTEX_WAKE, INT32_MAX, nullptr, nullptr,
          0);
}

/// True when the process is gone (or a zombie waiting to be reaped).
bool process_gone(pid_t pid) {
  if (kill(pid, 0) != 0 && errno == ESRCH) return true;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return false;
  const auto close = line.rfind(')');
  return close != std::string::npos && close + 2 < line.size() && line[close + 2] == 'Z';
}

}  // namespace

struct ShmReduce::Header {
  std::uint64_t token = 0;  ///< rank 0's random token: every rank checks it maps the same memory
  std::int32_t world = 0;
  std::atomic<std::int32_t> pid[kMaxRanks];
};

std::unique_ptr<ShmReduce> ShmReduce::open(c10d::Store& store, int rank, int world,
                                           const std::vector<int64_t>& bucket_sizes,
                                           std::chrono::milliseconds timeout, std::string* why) {
  std::unique_ptr<ShmReduce> s(new ShmReduce);
  s->rank_ = rank;
  s->world_ = world;
  s->sizes_ = bucket_sizes;
  s->timeout_ = timeout;
  for (const int64_t n : bucket_sizes) {
    s->offsets_.push_back(s->slot_floats_);
    s->slot_floats_ += (n + kAlign - 1) / kAlign * kAlign;
  }
  const std::size_t head = round_up(sizeof(Header) + bucket_sizes.size() * sizeof(Sync), kPage);
  s->bytes_ = head + static_cast<std::size_t>(world + 1) * s->slot_floats_ * sizeof(float);
  auto fail = [&](const std::string& m) -> std::unique_ptr<ShmReduce> {
    if (why) *why = m;
    if (rank == 0) store.set("shm/name", std::vector<uint8_t>{'-'});
    return nullptr;
  };
  if (world > kMaxRanks) return fail("more than " + std::to_string(kMaxRanks) + " ranks");
  std::uint64_t token = 0;
  int fd = -1;
  if (rank == 0) {
    std::random_device rd;
    token = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
    std::ostringstream name;
    name << "/dvlinit-" << std::hex << token;
    s->name_ = name.str();
    fd = shm_open(s->name_.c_str(), O_CREAT | O_EXCL | O_RDWR, 0600);
    if (fd < 0) return fail(s->name_ + ": " + std::strerror(errno));
    // Reserved now: a /dev/shm too small for it fails here, not with SIGBUS mid-training.
    const int err = posix_fallocate(fd, 0, static_cast<off_t>(s->bytes_));
    if (err != 0) {
      close(fd);
      shm_unlink(s->name_.c_str());
      return fail("/dev/shm" + s->name_ + ": " + std::to_string(s->bytes_ >> 20) +
                  " MiB: " + std::strerror(err));
    }
  } else {
    const auto v = store.get("shm/name");
    const std::string text(v.begin(), v.end());
    if (text == "-") return fail("rank 0 could not create it");
    std::istringstream in(text);
    in >> s->name_ >> std::hex >> token;
    fd = shm_open(s->name_.c_str(), O_RDWR, 0600);
    if (fd < 0) return fail(s->name_ + " not found: not on rank 0's machine");
    struct stat st {};
    if (fstat(fd, &st) != 0 || static_cast<std::size_t>(st.st_size) != s->bytes_) {
      close(fd);
      return fail(s->name_ + ": another size than rank 0's");
    }
  }
  s->base_ = mmap(nullptr, s->bytes_, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  close(fd);
  if (s->base_ == MAP_FAILED) {
    s->base_ = nullptr;
    if (rank == 0) shm_unlink(s->name_.c_str());
    return fail(s->name_ + ": mmap: " + std::strerror(errno));
  }
  s->header_ = static_cast<Header*>(s->base_);
  if (rank == 0) {
    new (s->header_) Header;
    for (std::size_t b = 0; b < bucket_sizes.size(); ++b)
      new (reinterpret_cast<Sync*>(s->header_ + 1) + b) Sync;
    s->header_->token = token;
    s->header_->world = world;
    std::ostringstream v;
    v << s->name_ << ' ' << std::hex << token;
    const std::string text = v.str();
    store.set("shm/name", std::vector<uint8_t>(text.begin(), text.end()));
  } else if (s->header_->token != token || s->header_->world != world) {
    return fail(s->name_ + ": not the memory rank 0 wrote");
  }
  s->header_->pid[rank].store(getpid());
  s->thread_ = std::thread([p = s.get()] { p->run(); });
  return s;
}

void ShmReduce::unlink() {
  if (rank_ == 0 && !name_.empty()) shm_unlink(name_.c_str());
  name_.clear();
}

ShmReduce::~ShmReduce() {
  {
    std::lock_guard<std::mutex> lock(m_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (base_) munmap(base_, bytes_);
  unlink();
}

float* ShmReduce::slot(std::size_t b) {
  auto* slots = reinterpret_cast<float*>(
      static_cast<char*>(base_) + round_up(sizeof(Header) + sizes_.size() * sizeof(Sync), kPage));
  return slots + rank_ * slot_floats_ + offsets_[b];
}

void ShmReduce::begin_step() {
  std::lock_guard<std::mutex> lock(m_);
  queue_.clear();
  next_ = done_ = 0;
  ++step_;
}

void ShmReduce::queue(std::size_t b, float* out) {
  {
    std::lock_guard<std::mutex> lock(m_);
    queue_.emplace_back(b, out);
  }
  cv_.notify_all();
}

void ShmReduce::wait_all() {
  std::unique_lock<std::mutex> lock(m_);
  cv_.wait(lock, [&] { return done_ == queue_.size() || !error_.empty(); });
  if (!error_.empty()) throw std::runtime_error(error_);
}

void ShmReduce::run() {
  for (;;) {
    std::pair<std::size_t, float*> item;
    {
      std::unique_lock<std::mutex> lock(m_);
      cv_.wait(lock, [&] { return stop_ || next_ < queue_.size(); });
      if (stop_) return;
      item = queue_[next_++];
    }
    try {
      reduce(item.first, item.second);
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(m_);
      error_ = e.what();
      cv_.notify_all();
      return;
    }
    {
      std::lock_guard<std::mutex> lock(m_);
      ++done_;
    }
    cv_.notify_all();
  }
}

void ShmReduce::wait_counter(std::atomic<std::uint32_t>& c, std::uint32_t target,
                             const char* phase) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto next_check = start + std::chrono::milliseconds(100);
  for (;;) {
    const std::uint32_t v = c.load(std::memory_order_acquire);
    if (static_cast<std::int32_t>(v - target) >= 0) return;
    timespec ts{0, 50 * 1000 * 1000};
    syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&c), FUTEX_WAIT, v, &ts, nullptr, 0);
    {
      std::lock_guard<std::mutex> lock(m_);
      if (stop_) throw std::runtime_error("stopped");
    }
    const auto now = Clock::now();
    if (now >= next_check) {
      next_check = now + std::chrono::milliseconds(100);
      for (int r = 0; r < world_; ++r) {
        const pid_t pid = header_->pid[r].load();
        if (r != rank_ && pid > 0 && process_gone(pid))
          throw std::runtime_error("rank " + std::to_string(r) + " (pid " + std::to_string(pid) +
                                   ") is gone");
      }
    }
    if (now - start > timeout_)
      throw std::runtime_error(std::string("no ") + phase + " from the other ranks within " +
                               std::to_string(timeout_.count() / 1000) + " s");
  }
}

void ShmReduce::reduce(std::size_t b, float* out) {
  auto& sync = reinterpret_cast<Sync*>(header_ + 1)[b];
  const std::uint32_t target = step_ * static_cast<std::uint32_t>(world_);
  sync.ready.fetch_add(1, std::memory_order_acq_rel);
  futex_wake(sync.ready);
  wait_counter(sync.ready, target, "gradients");
  // Reduce-scatter: this rank's 1/N of the bucket, summed over the slots in rank order.
  const int64_t n = sizes_[b], lo = n * rank_ / world_, hi = n * (rank_ + 1) / world_;
  float* const base = slot(b) - rank_ * slot_floats_;
  float* const res = base + world_ * slot_floats_;
  constexpr int64_t kBlock = 4096;
  for (int64_t i0 = lo; i0 < hi; i0 += kBlock) {
    const int64_t i1 = std::min(hi, i0 + kBlock);
    const float* a = base + i0;
    const float* c = base + slot_floats_ + i0;
    float* o = res + i0;
    for (int64_t i = 0; i < i1 - i0; ++i) o[i] = a[i] + c[i];
    for (int r = 2; r < world_; ++r) {
      const float* s = base + r * slot_floats_ + i0;
      for (int64_t i = 0; i < i1 - i0; ++i) o[i] += s[i];
    }
  }
  sync.reduced.fetch_add(1, std::memory_order_acq_rel);
  futex_wake(sync.reduced);
  wait_counter(sync.reduced, target, "sums");
  // All-gather: the whole sum, out of the shared segment.
  std::memcpy(out, res, static_cast<std::size_t>(n) * sizeof(float));
}

}  // namespace dvlinit::train
