#pragma once
/// The gradient all-reduce of ranks on one machine through shared memory (internal to
/// distributed.cpp). Gloo's all-reduce moves every byte through loopback TCP: about 9 ms of
/// CPU per rank for ResAlignNet's 15 MB of gradients, a quarter of a 1-thread step at batch
/// 64, on cores the ranks' own computation needs. Here each rank's gradients are written
/// (by the autograd hooks) into its slot of a segment every rank maps; a comm thread per rank
/// sums its 1/N of every bucket over the slots into a shared result (reduce-scatter) and
/// copies the whole result out (all-gather): 3 passes over the gradients instead of socket
/// copies. Summed in rank order, so every rank gets the same bits; for 2 ranks the same as
/// Gloo's ring (a + b).
///
/// Synchronisation: per bucket two counters in the segment, bumped once per step by every
/// rank (futex wake-ups, no spinning); a rank waits for N x step. A wait gives up when a
/// peer process is gone (its pid, checked every 100 ms) or after the timeout.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace c10d {
class Store;
}

namespace dvlinit::train {

class ShmReduce {
 public:
  /// Maps a segment for buckets of these sizes [floats], created by rank 0 under a random name
  /// published in the store and unlinked once every rank has it open. Null (why set) when it
  /// cannot be created or opened here; every rank must then agree (a collective) on whether to
  /// use it.
  static std::unique_ptr<ShmReduce> open(c10d::Store& store, int rank, int world,
                                         const std::vector<int64_t>& bucket_sizes,
                                         std::chrono::milliseconds timeout, std::string* why);
  /// Rank 0: removes the segment's name (call once every rank has opened it).
  void unlink();
  ~ShmReduce();

  /// This rank's slot for bucket b (bucket_sizes[b] floats): the gradients go here.
  float* slot(std::size_t b);
  /// Starts a step: every bucket must then be queued once (in the same order on every rank).
  void begin_step();
  /// Queues bucket b: its sum over ranks lands in out (bucket_sizes[b] floats).
  void queue(std::size_t b, float* out);
  /// Blocks until every queued bucket is done; throws std::runtime_error (a peer gone, the
  /// timeout) naming the rank when known.
  void wait_all();

 private:
  ShmReduce() = default;
  void run();
  void reduce(std::size_t b, float* out);
  void wait_counter(std::atomic<std::uint32_t>& c, std::uint32_t target, const char* phase);

  struct Header;
  int rank_ = 0, world_ = 1;
  std::vector<int64_t> sizes_, offsets_;  ///< per bucket, in floats within a slot
  int64_t slot_floats_ = 0;
  std::size_t bytes_ = 0;
  void* base_ = nullptr;
  Header* header_ = nullptr;
  std::string name_;
  std::chrono::milliseconds timeout_{60000};
  std::uint32_t step_ = 0;

  std::thread thread_;
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<std::pair<std::size_t, float*>> queue_;
  std::size_t next_ = 0, done_ = 0;
  bool stop_ = false;
  std::string error_;
};

}  // namespace dvlinit::train
