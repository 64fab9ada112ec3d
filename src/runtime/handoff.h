// A wait-free "latest value" slot between one producer thread and one
// consumer thread (a triple buffer): the inference thread publishes chunks,
// the control thread takes the newest at its tick. Neither side ever waits
// for the other or takes a lock, so a slow model cannot stall a tick; a
// value published before the previous one was taken replaces it (newest
// wins, counted as overwritten).
//
// Three slots: the producer owns `back_`, the consumer `front_`, and the
// third index sits in `middle_` with a fresh bit. publish() swaps back and
// middle (setting fresh); take() swaps front and middle when fresh. The
// acquire/release exchanges order the slot's contents with its index.
//
// Threading: exactly one producer calling write_slot()/publish(), exactly
// one consumer calling take(). T is copied into its slot (no allocation
// when T allocates nothing). Torch-free, header only.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

namespace sensvla::runtime {

template <class T>
class LatestSlot {
 public:
  // Producer: the slot to fill before publish().
  T& write_slot() noexcept { return slots_[back_]; }
  // Producer: makes the filled slot the newest; true if it replaced a value
  // the consumer never took.
  bool publish() noexcept {
    const uint8_t previous = middle_.exchange(static_cast<uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = previous & kIndex;
    const bool overwrote = (previous & kFresh) != 0;
    if (overwrote) overwritten_.fetch_add(1, std::memory_order_relaxed);
    return overwrote;
  }
  // Consumer: the newest value published since the last take, or nullptr.
  // The pointer stays valid until the next take().
  const T* take() noexcept {
    if ((middle_.load(std::memory_order_acquire) & kFresh) == 0) return nullptr;
    const uint8_t previous = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = previous & kIndex;
    return &slots_[front_];
  }
  int64_t overwritten() const noexcept { return overwritten_.load(std::memory_order_relaxed); }

 private:
  static constexpr uint8_t kIndex = 3, kFresh = 4;
  std::array<T, 3> slots_{};
  uint8_t back_ = 0;                 // producer's
  std::atomic<uint8_t> middle_{1};   // shared: index | fresh
  uint8_t front_ = 2;                // consumer's
  std::atomic<int64_t> overwritten_{0};
};

}  // namespace sensvla::runtime
