#pragma once
// Private to robot/sound: a real-to-complex FFT of one size and its inverse on FFTW3. The plans
// are made once per object; FFTW's planner is not thread-safe, so planning takes a global lock
// (executing a plan is thread-safe).

#include <complex>
#include <cstddef>
#include <span>
#include <vector>

namespace doggy::sound::detail {

class RealFft {
 public:
  explicit RealFft(std::size_t size);
  ~RealFft();
  RealFft(const RealFft&) = delete;
  RealFft& operator=(const RealFft&) = delete;

  std::size_t size() const { return size_; }
  std::size_t bins() const { return size_ / 2 + 1; }

  /// The spectrum of `signal` zero-padded (or cut) to size(): bins() values.
  std::vector<std::complex<double>> forward(std::span<const double> signal);
  /// The real signal of a spectrum of bins() values, scaled by 1/size() so inverse(forward(x)) == x.
  std::vector<double> inverse(std::span<const std::complex<double>> spectrum);

 private:
  std::size_t size_;
  double* real_;
  void* complex_;  // fftw_complex*, kept out of this header
  void* forward_plan_;
  void* inverse_plan_;
};

/// The smallest power of two ≥ count.
std::size_t nextPowerOfTwo(std::size_t count);

/// The full linear convolution of `a` and `b` (size a + b − 1) through one FFT of each.
std::vector<double> convolve(std::span<const double> a, std::span<const double> b);

}  // namespace doggy::sound::detail
