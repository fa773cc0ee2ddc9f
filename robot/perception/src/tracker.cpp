// The ball tracker (tracker.hpp).

#include "doggy/perception/tracker.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "doggy/perception/assignment.hpp"

namespace doggy::perception {
namespace {

// Below ground by this much, a track is no ball in flight any more.
constexpr double kBelowGround_m = -0.5;
// A seed pairs with a candidate this many standard deviations beyond the reach max speed × Δt.
constexpr double kSeedSigmas = 3.0;

double missScore(const TrackerSettings& s) { return std::log(1.0 - s.detection_probability); }

/// The score of a hit: log(P_D / λ) plus the log density of the innovation.
double hitScore(const TrackerSettings& s, const Innovation& inn) {
  return std::log(s.detection_probability / s.clutter_density_per_m3) - 0.5 * (inn.mahalanobis2 + inn.logDeterminant);
}

void remember(std::deque<bool>& recent, bool hit, int window) {
  recent.push_back(hit);
  while (static_cast<int>(recent.size()) > window) recent.pop_front();
}

int recentHits(const Track& track) {
  return static_cast<int>(std::count(track.recent_hits.begin(), track.recent_hits.end(), true));
}

}  // namespace

TrackerSettings defaultTrackerSettings(const ball::BallProperties& ball) {
  TrackerSettings settings;
  settings.ball = ball;
  return settings;
}

Plausibility checkPlausibility(const std::deque<TrackObservation>& history, const BallEstimate& estimate,
                               const TrackerSettings& settings) {
  Plausibility result;
  if (static_cast<int>(history.size()) < settings.plausibility_points) return result;
  // θ = (p, v, a) at the latest candidate's time; z_i = p + v t_i + a t_i²/2 + noise (R_i).
  const double t0 = history.back().time_s;
  Eigen::Matrix<double, 9, 9> normal = Eigen::Matrix<double, 9, 9>::Zero();
  Eigen::Matrix<double, 9, 1> rhs = Eigen::Matrix<double, 9, 1>::Zero();
  for (const TrackObservation& o : history) {
    const double t = o.time_s - t0;
    Eigen::Matrix<double, 3, 9> a;
    a << Eigen::Matrix3d::Identity(), t * Eigen::Matrix3d::Identity(), 0.5 * t * t * Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d w = o.covariance_m2.inverse();
    normal += a.transpose() * w * a;
    rhs += a.transpose() * w * o.position_m;
  }
  const Eigen::FullPivLU<Eigen::Matrix<double, 9, 9>> lu(normal);
  if (!lu.isInvertible()) return result;
  const Eigen::Matrix<double, 9, 1> theta = lu.solve(rhs);
  const Eigen::Matrix<double, 9, 9> cov = lu.inverse();
  result.checked = true;
  const Eigen::Vector3d v = theta.segment<3>(3);
  result.speed_mps = v.norm();
  const Eigen::Vector3d direction = result.speed_mps > 0.0 ? Eigen::Vector3d(v / result.speed_mps) : Eigen::Vector3d::UnitX();
  result.speed_sigma_mps = std::sqrt(direction.dot(cov.block<3, 3>(3, 3) * direction));
  result.acceleration_m_per_s2 = theta.tail<3>();
  // The model's acceleration along the window: the mean of its values at the fitted velocities.
  const ball::BallProperties model = withDrag(settings.ball, settings.drag_estimated ? estimate.dragCoefficient() : 0.0);
  const double t_mid = 0.5 * (history.front().time_s - t0);
  const Eigen::Vector3d expected = 0.5 * (ball::acceleration(model, v) + ball::acceleration(model, v + result.acceleration_m_per_s2 * t_mid));
  const double tol2 = settings.acceleration_tolerance_m_per_s2 * settings.acceleration_tolerance_m_per_s2;
  const Eigen::Matrix3d s = cov.block<3, 3>(6, 6) + tol2 * Eigen::Matrix3d::Identity();
  const Eigen::Vector3d e = result.acceleration_m_per_s2 - expected;
  result.acceleration_chi2 = e.dot(s.llt().solve(e));
  const bool speed_ok = result.speed_mps - 2.0 * result.speed_sigma_mps >= settings.min_speed_mps &&
                        result.speed_mps <= settings.max_speed_mps;
  result.passed = speed_ok && result.acceleration_chi2 <= settings.plausibility_chi2;
  return result;
}

Tracker::Tracker(TrackerSettings settings) : settings_(std::move(settings)) {}

const Track* Tracker::chosen() const {
  const Track* best = nullptr;
  for (const Track& track : tracks_) {
    if (track.status != TrackStatus::kConfirmed) continue;
    if (best == nullptr || track.score > best->score) best = &track;
  }
  return best;
}

Eigen::MatrixXd Tracker::assignmentCosts(const StereoFrame& frame, const std::vector<BallEstimate>& predicted) const {
  // Rows: tracks, then one dummy per candidate (the candidate starts or seeds nothing of a
  // track: score 0, the clutter reference). Columns: candidates, then one "miss" per track.
  const int n_tracks = static_cast<int>(tracks_.size());
  const int n_candidates = static_cast<int>(frame.candidates.size());
  const int n = n_tracks + n_candidates;
  Eigen::MatrixXd cost = Eigen::MatrixXd::Constant(n, n, kForbiddenCost);
  for (int t = 0; t < n_tracks; ++t) {
    for (int c = 0; c < n_candidates; ++c) {
      const StereoCandidate& candidate = frame.candidates[static_cast<std::size_t>(c)];
      const Innovation inn = innovation(predicted[static_cast<std::size_t>(t)], candidate.position_W_m, candidate.covariance_m2);
      if (inn.mahalanobis2 <= settings_.gate_mahalanobis2) cost(t, c) = -hitScore(settings_, inn);
    }
    cost(t, n_candidates + t) = -missScore(settings_);
  }
  cost.bottomRows(n_candidates).rightCols(n_tracks).setZero();
  for (int c = 0; c < n_candidates; ++c) cost(n_tracks + c, c) = 0.0;
  return cost;
}

void Tracker::applyAssignment(const StereoFrame& frame, const std::vector<BallEstimate>& predicted,
                              const std::vector<int>& assignment, std::vector<bool>& taken) {
  const int n_candidates = static_cast<int>(frame.candidates.size());
  for (std::size_t t = 0; t < tracks_.size(); ++t) {
    Track& track = tracks_[t];
    const int c = assignment[t];
    const bool hit = c < n_candidates && c >= 0;
    track.candidate = hit ? c : -1;
    remember(track.recent_hits, hit, settings_.confirm_window);
    if (!hit) {
      track.estimate = predicted[t];
      track.score += missScore(settings_);
      ++track.consecutive_misses;
      continue;
    }
    const StereoCandidate& candidate = frame.candidates[static_cast<std::size_t>(c)];
    const Innovation inn = innovation(predicted[t], candidate.position_W_m, candidate.covariance_m2);
    track.score += hitScore(settings_, inn);
    track.last_nis = inn.mahalanobis2;
    track.estimate = update(predicted[t], candidate.position_W_m, candidate.covariance_m2);
    if (!settings_.drag_estimated) track.estimate.mean(6) = 0.0;
    ++track.hits;
    track.consecutive_misses = 0;
    track.history.push_back({frame.time_s, candidate.position_W_m, candidate.covariance_m2});
    while (static_cast<int>(track.history.size()) > settings_.plausibility_window) track.history.pop_front();
    taken[static_cast<std::size_t>(c)] = true;
  }
}

Track Tracker::newTrack(const Seed& seed, const StereoCandidate& candidate, double time_s) {
  // Two points: p = z₂, v = (z₂ − z₁)/Δt + g Δt/2 (the chord's velocity is the midpoint's).
  const double dt = time_s - seed.time_s;
  const Eigen::Matrix3d& r1 = seed.observation.covariance_m2;
  const Eigen::Matrix3d& r2 = candidate.covariance_m2;
  Track track;
  track.id = next_id_++;
  track.start_time_s = seed.time_s;
  track.start_position_m = seed.observation.position_m;
  track.estimate.time_s = time_s;
  track.estimate.mean << candidate.position_W_m,
      (candidate.position_W_m - seed.observation.position_m) / dt + 0.5 * settings_.ball.gravity() * dt,
      settings_.drag_estimated ? settings_.ball.drag_coefficient : 0.0;
  BallCovariance p = BallCovariance::Zero();
  p.block<3, 3>(0, 0) = r2;
  p.block<3, 3>(0, 3) = r2 / dt;
  p.block<3, 3>(3, 0) = r2 / dt;
  p.block<3, 3>(3, 3) = (r1 + r2) / (dt * dt);
  p(6, 6) = settings_.drag_estimated ? settings_.drag_prior_sigma * settings_.drag_prior_sigma : 0.0;
  track.estimate.covariance = p;
  track.hits = 2;
  track.recent_hits = {true, true};
  track.history = {seed.observation, {time_s, candidate.position_W_m, candidate.covariance_m2}};
  return track;
}

void Tracker::startTracks(const StereoFrame& frame, const std::vector<bool>& taken, TrackerFrameStats& stats) {
  std::vector<Seed> fresh;
  for (std::size_t c = 0; c < frame.candidates.size(); ++c) {
    if (taken[c]) continue;
    const StereoCandidate& candidate = frame.candidates[c];
    for (const Seed& seed : seeds_) {
      const double dt = frame.time_s - seed.time_s;
      const double spread = std::sqrt((seed.observation.covariance_m2 + candidate.covariance_m2).trace());
      const double reach = settings_.max_speed_mps * dt + kSeedSigmas * spread;
      if (dt <= 0.0 || (candidate.position_W_m - seed.observation.position_m).norm() > reach) continue;
      tracks_.push_back(newTrack(seed, candidate, frame.time_s));
      ++stats.started;
    }
    fresh.push_back({frame.time_s, frame.index, {frame.time_s, candidate.position_W_m, candidate.covariance_m2}});
  }
  std::erase_if(seeds_, [&](const Seed& s) { return frame.index - s.frame_index >= settings_.seed_max_age_frames; });
  seeds_.insert(seeds_.end(), fresh.begin(), fresh.end());
}

void Tracker::reviewTracks(TrackerFrameStats& stats) {
  std::vector<Track> kept;
  kept.reserve(tracks_.size());
  for (Track& track : tracks_) {
    if (track.candidate >= 0) track.plausibility = checkPlausibility(track.history, track.estimate, settings_);
    const bool implausible = track.plausibility.checked && !track.plausibility.passed;
    const bool full = static_cast<int>(track.history.size()) >= settings_.confirm_window;
    // A tentative track gets until its window is full to show it is a ball; a confirmed one
    // that stops looking like one was a mistake.
    const bool reject = implausible && (full || track.status == TrackStatus::kConfirmed);
    const int max_misses = track.status == TrackStatus::kConfirmed ? settings_.confirmed_max_misses
                                                                  : settings_.tentative_max_misses;
    if (reject || track.consecutive_misses > max_misses || track.estimate.mean(2) < kBelowGround_m ||
        !track.estimate.mean.allFinite()) {
      ++stats.deleted;
      stats.rejected += reject ? 1 : 0;
      continue;
    }
    if (track.status == TrackStatus::kTentative && recentHits(track) >= settings_.confirm_hits &&
        track.score >= settings_.confirm_score && track.plausibility.passed) {
      track.status = TrackStatus::kConfirmed;
    }
    (track.status == TrackStatus::kConfirmed ? stats.confirmed : stats.tentative) += 1;
    kept.push_back(std::move(track));
  }
  tracks_ = std::move(kept);
}

TrackerFrameStats Tracker::process(const StereoFrame& frame) {
  TrackerFrameStats stats;
  stats.candidates = static_cast<int>(frame.candidates.size());
  if (frame.time_s <= last_time_s_) return stats;
  last_time_s_ = frame.time_s;
  std::vector<BallEstimate> predicted;
  predicted.reserve(tracks_.size());
  for (const Track& track : tracks_) {
    predicted.push_back(predict(track.estimate, frame.time_s - track.estimate.time_s, settings_.ball, settings_.noise,
                                settings_.drag_estimated));
  }
  std::vector<bool> taken(frame.candidates.size(), false);
  if (!tracks_.empty()) {
    const std::vector<int> assignment = minimumCostAssignment(assignmentCosts(frame, predicted));
    applyAssignment(frame, predicted, assignment, taken);
  }
  startTracks(frame, taken, stats);
  reviewTracks(stats);
  return stats;
}

}  // namespace doggy::perception
