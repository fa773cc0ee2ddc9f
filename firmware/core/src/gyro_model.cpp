#include "doggy/fw/gyro_model.hpp"

#include "doggy/fw/chain_rotations.hpp"

namespace doggy::fw {

void sinCos(float angle_rad, float& sine, float& cosine) {
  // k = round(angle / (π/2)); r = angle − k π/2 in two parts so r keeps its precision.
  constexpr float kTwoOverPi = 0.636619772F;
  constexpr float kHalfPiHigh = 1.5703125F;             // exact in 8 bits
  constexpr float kHalfPiLow = 4.83826794897e-4F;       // π/2 − kHalfPiHigh
  const float scaled = angle_rad * kTwoOverPi;
  const int quadrant = static_cast<int>(scaled < 0.0F ? scaled - 0.5F : scaled + 0.5F);
  const float k = static_cast<float>(quadrant);
  const float r = (angle_rad - k * kHalfPiHigh) - k * kHalfPiLow;
  const float r2 = r * r;
  // Taylor to r⁷ and r⁸: on |r| ≤ π/4 the remainders are below 3e-7 and 3e-8.
  const float s = r * (1.0F + r2 * (-1.0F / 6.0F + r2 * (1.0F / 120.0F + r2 * (-1.0F / 5040.0F))));
  const float c = 1.0F + r2 * (-0.5F + r2 * (1.0F / 24.0F + r2 * (-1.0F / 720.0F + r2 * (1.0F / 40320.0F))));
  switch (quadrant & 3) {
    case 0: sine = s; cosine = c; break;
    case 1: sine = c; cosine = -s; break;
    case 2: sine = -s; cosine = -c; break;
    default: sine = -c; cosine = s; break;
  }
}

namespace {

// The fixed rotations are signed permutations (one ±1 per column, Appendix A): column j of F
// takes column sourceRow(F, j) of r, negated if that entry is −1. Found at compile time, so
// r ← r · F is nine moves, no multiplication by 0 or ±1 (the same numbers as the product).
constexpr int sourceRow(const FixedRotation& f, int j) {
  return f[j] != 0 ? 0 : (f[3 + j] != 0 ? 1 : 2);
}
constexpr bool isSignedPermutation(const FixedRotation& f) {
  for (int j = 0; j < 3; ++j) {
    int nonzero = 0;
    for (int k = 0; k < 3; ++k) {
      if (f[3 * k + j] != 0) {
        ++nonzero;
        if (f[3 * k + j] != 1 && f[3 * k + j] != -1) return false;
      }
    }
    if (nonzero != 1) return false;
  }
  return true;
}

// r ← r · F for a fixed rotation F.
template <const FixedRotation& kF>
void multiplyFixed(float r[3][3]) {
  static_assert(isSignedPermutation(kF), "the chain's fixed rotations are signed permutations");
  float out[3][3];
  for (int j = 0; j < 3; ++j) {
    const int k = sourceRow(kF, j);
    const bool negative = kF[3 * k + j] < 0;
    for (int i = 0; i < 3; ++i) out[i][j] = negative ? -r[i][k] : r[i][k];
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r[i][j] = out[i][j];
  }
}

// r ← r · R_z(q): mixes the first two columns (serial_chain.hpp's convention).
void turnAboutZ(float r[3][3], float angle_rad) {
  float s = 0.0F, c = 1.0F;
  sinCos(angle_rad, s, c);
  for (int i = 0; i < 3; ++i) {
    const float x = r[i][0], y = r[i][1];
    r[i][0] = c * x + s * y;
    r[i][1] = c * y - s * x;
  }
}

}  // namespace

GyroMaps gyroMaps(const float q_fb_rad[kBearingLinkCoordinates]) {
  constexpr int kYaw = 2;
  float r[3][3] = {{1.0F, 0.0F, 0.0F}, {0.0F, 1.0F, 0.0F}, {0.0F, 0.0F, 1.0F}};
  float axis[kBearingLinkCoordinates][3];  // z_j in world coordinates
  float yaw_body[3][3] = {};
  // Joint j: the fixed rotation to its frame, its axis z_j, then its own turn q_j.
  const auto joint = [&](int j) {
    for (int i = 0; i < 3; ++i) axis[j][i] = r[i][2];
    turnAboutZ(r, q_fb_rad[j]);
  };
  multiplyFixed<kWorldToBearing1Rotation>(r);
  joint(0);
  multiplyFixed<kBearing1ToBearing2Rotation>(r);
  joint(1);
  multiplyFixed<kBearing2ToYawRotation>(r);
  joint(kYaw);
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) yaw_body[i][k] = r[i][k];
  }
  multiplyFixed<kYawToPitchRotation>(r);
  joint(3);
  multiplyFixed<kPitchToRollRotation>(r);
  joint(4);
  multiplyFixed<kRollToHeadRotation>(r);  // the head frame EOF

  GyroMaps maps{};
  for (int j = 0; j < kBearingLinkCoordinates; ++j) {
    for (int i = 0; i < 3; ++i) {
      // (Rᵀ z_j)_i = Σ_k R_ki z_jk: the axis in the frame's own coordinates.
      maps.head[i][j] = r[0][i] * axis[j][0] + r[1][i] * axis[j][1] + r[2][i] * axis[j][2];
      maps.body[i][j] = j <= kYaw ? yaw_body[0][i] * axis[j][0] + yaw_body[1][i] * axis[j][1] +
                                        yaw_body[2][i] * axis[j][2]
                                  : 0.0F;
    }
  }
  return maps;
}

}  // namespace doggy::fw
