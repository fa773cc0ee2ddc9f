#pragma once
// The gain schedule the microcontroller plays (thesis ch. 7 step 3, Pseudo Code 1 lines 7 and 14):
// steps of the affine policy keyed by the sample index from which each is valid. A GAINS frame
// (first sample s, count c) replaces every step from s on — the overlapping tail of the previous
// frame — and appends the rest; steps for samples already past are dropped. The schedule covers
// one contiguous range [begin, end) of samples; a frame that starts after `end` leaves a gap, so
// it replaces the schedule (the samples in between have no law: the firmware falls back there).
//
// Storage is a ring indexed by sample mod kCapacity, so a lookup is one mask and a frame copies
// only its own steps.

#include <cstdint>

#include "doggy/fw/messages.hpp"

namespace doggy::fw {

class GainSchedule {
 public:
  /// Steps held: 32 samples = 128 ms ahead, three 50 Hz updates of 2·N_up steps.
  static constexpr std::uint32_t kCapacity = 32;
  static_assert((kCapacity & (kCapacity - 1)) == 0, "a power of two: the ring index is a mask");

  struct InsertResult {
    std::uint32_t accepted = 0;
    std::uint32_t stale = 0;  ///< steps for samples before `now`, dropped
  };

  /// Inserts `count` steps valid from `first_sample` on, at the current sample `now`.
  InsertResult insert(std::uint32_t first_sample, const GainStep* steps, std::uint32_t count, std::uint32_t now);

  /// insert() in two halves, for a caller that decodes the steps straight into the ring (the
  /// firmware's GAINS path: no 2 kB GainsMessage in between). reserve() takes the range as
  /// insert() does and says which steps to write: step `skip + i` of the frame goes to
  /// slot(first + i) for i < accepted. The slots hold stale steps until written.
  struct Reservation {
    std::uint32_t first = 0;  ///< the sample of the first step kept
    std::uint32_t skip = 0;   ///< the frame's steps dropped in front (stale)
    InsertResult result;
  };
  Reservation reserve(std::uint32_t first_sample, std::uint32_t count, std::uint32_t now);
  GainStep& slot(std::uint32_t sample) { return steps_[sample & (kCapacity - 1)]; }

  /// The step for `sample`, or nullptr if the schedule has none.
  const GainStep* find(std::uint32_t sample) const;

  /// Forgets every step before `sample` (they will not be played any more).
  void dropBefore(std::uint32_t sample);

  void clear() { begin_ = end_ = 0; }
  std::uint32_t begin() const { return begin_; }
  std::uint32_t end() const { return end_; }  ///< first sample without a step
  bool empty() const { return begin_ == end_; }

 private:
  GainStep steps_[kCapacity] = {};
  std::uint32_t begin_ = 0;
  std::uint32_t end_ = 0;
};

/// Whether every number of a step is finite (a non-finite gain must never be played).
bool allFinite(const GainStep& step);

}  // namespace doggy::fw
