#include "doggy/fw/gain_schedule.hpp"

namespace doggy::fw {

namespace {
// Sample indices wrap at 2^32 (after 199 days at 250 Hz); compare them as serial numbers.
bool before(std::uint32_t a, std::uint32_t b) { return static_cast<std::int32_t>(a - b) < 0; }

}  // namespace

bool allFinite(const GainStep& step) {
  for (float v : step.u_ff_Nm) {
    if (!isFinite(v)) return false;
  }
  for (const auto& row : step.gain) {
    for (float v : row) {
      if (!isFinite(v)) return false;
    }
  }
  for (float v : step.x_ref) {
    if (!isFinite(v)) return false;
  }
  return true;
}

GainSchedule::Reservation GainSchedule::reserve(std::uint32_t first_sample, std::uint32_t count, std::uint32_t now) {
  Reservation r;
  std::uint32_t skip = 0;
  if (before(first_sample, now)) {  // steps for samples already past: dropped (thesis ch. 7)
    skip = now - first_sample;
    if (skip > count) skip = count;
    r.result.stale = skip;
  }
  r.skip = skip;
  r.first = first_sample + skip;
  std::uint32_t n = count - skip;
  if (n == 0) return r;
  if (n > kCapacity) n = kCapacity;  // never more than the ring holds; the rest would be too far ahead

  dropBefore(now);
  if (empty() || before(end_, r.first) || before(r.first, begin_)) {
    begin_ = r.first;  // a gap or a restart: the new frame is the schedule
  }
  end_ = r.first + n;  // the overlapping tail is replaced
  if (end_ - begin_ > kCapacity) begin_ = end_ - kCapacity;  // the oldest steps were overwritten
  r.result.accepted = n;
  return r;
}

GainSchedule::InsertResult GainSchedule::insert(std::uint32_t first_sample, const GainStep* steps,
                                                std::uint32_t count, std::uint32_t now) {
  const Reservation r = reserve(first_sample, count, now);
  for (std::uint32_t i = 0; i < r.result.accepted; ++i) slot(r.first + i) = steps[r.skip + i];
  return r.result;
}

const GainStep* GainSchedule::find(std::uint32_t sample) const {
  if (before(sample, begin_) || !before(sample, end_)) return nullptr;
  return &steps_[sample & (kCapacity - 1)];
}

void GainSchedule::dropBefore(std::uint32_t sample) {
  if (empty()) return;
  if (!before(sample, end_)) {
    begin_ = end_;
  } else if (before(begin_, sample)) {
    begin_ = sample;
  }
}

}  // namespace doggy::fw
