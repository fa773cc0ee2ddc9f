#include "real_fft.hpp"

#include <algorithm>
#include <mutex>
#include <stdexcept>

#include <fftw3.h>

namespace doggy::sound::detail {
namespace {

std::mutex& plannerMutex() {
  static std::mutex mutex;
  return mutex;
}

}  // namespace

RealFft::RealFft(std::size_t size) : size_(size) {
  if (size < 2) throw std::invalid_argument("RealFft: size must be at least 2");
  real_ = fftw_alloc_real(size_);
  auto* complex = fftw_alloc_complex(bins());
  complex_ = complex;
  const int n = static_cast<int>(size_);
  const std::lock_guard lock(plannerMutex());
  // FFTW_ESTIMATE: plans in microseconds; measuring would cost more than a scene's transforms.
  forward_plan_ = fftw_plan_dft_r2c_1d(n, real_, complex, FFTW_ESTIMATE);
  inverse_plan_ = fftw_plan_dft_c2r_1d(n, complex, real_, FFTW_ESTIMATE);
}

RealFft::~RealFft() {
  const std::lock_guard lock(plannerMutex());
  fftw_destroy_plan(static_cast<fftw_plan>(forward_plan_));
  fftw_destroy_plan(static_cast<fftw_plan>(inverse_plan_));
  fftw_free(real_);
  fftw_free(complex_);
}

std::vector<std::complex<double>> RealFft::forward(std::span<const double> signal) {
  const std::size_t used = std::min(signal.size(), size_);
  std::copy_n(signal.begin(), used, real_);
  std::fill(real_ + used, real_ + size_, 0.0);
  fftw_execute(static_cast<fftw_plan>(forward_plan_));
  const auto* complex = static_cast<const fftw_complex*>(complex_);
  std::vector<std::complex<double>> spectrum(bins());
  for (std::size_t bin = 0; bin < bins(); ++bin) spectrum[bin] = {complex[bin][0], complex[bin][1]};
  return spectrum;
}

std::vector<double> RealFft::inverse(std::span<const std::complex<double>> spectrum) {
  if (spectrum.size() != bins()) throw std::invalid_argument("RealFft::inverse: wrong number of bins");
  auto* complex = static_cast<fftw_complex*>(complex_);
  for (std::size_t bin = 0; bin < bins(); ++bin) {
    complex[bin][0] = spectrum[bin].real();
    complex[bin][1] = spectrum[bin].imag();
  }
  fftw_execute(static_cast<fftw_plan>(inverse_plan_));  // c2r overwrites its input: it is a copy
  std::vector<double> signal(real_, real_ + size_);
  const double scale = 1.0 / static_cast<double>(size_);
  for (double& value : signal) value *= scale;
  return signal;
}

std::size_t nextPowerOfTwo(std::size_t count) {
  std::size_t power = 1;
  while (power < count) power *= 2;
  return power;
}

std::vector<double> convolve(std::span<const double> a, std::span<const double> b) {
  if (a.empty() || b.empty()) return {};
  const std::size_t result_size = a.size() + b.size() - 1;
  RealFft fft(nextPowerOfTwo(std::max<std::size_t>(result_size, 2)));
  std::vector<std::complex<double>> product = fft.forward(a);
  const std::vector<std::complex<double>> spectrum_b = fft.forward(b);
  for (std::size_t bin = 0; bin < product.size(); ++bin) product[bin] *= spectrum_b[bin];
  std::vector<double> result = fft.inverse(product);
  result.resize(result_size);
  return result;
}

}  // namespace doggy::sound::detail
