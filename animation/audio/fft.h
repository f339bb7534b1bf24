// Real FFT of a fixed even size (KissFFT, BSD-3, from Debian's libkissfft-dev). Unnormalised in both
// directions: inverse(forward(x)) = n * x.
#pragma once

#include <complex>
#include <cstddef>
#include <memory>
#include <span>

namespace prosody::audio {

class RealFft {
 public:
  explicit RealFft(size_t n);  // n even
  ~RealFft();
  RealFft(const RealFft&) = delete;
  RealFft& operator=(const RealFft&) = delete;

  size_t size() const { return n_; }
  // in: n samples; out: n/2 + 1 bins, X[k] = sum_n x[n] e^{-2 pi i k n / N}.
  void forward(std::span<const float> in, std::span<std::complex<float>> out) const;
  // in: n/2 + 1 bins; out: n samples.
  void inverse(std::span<const std::complex<float>> in, std::span<float> out) const;

 private:
  struct Plans;
  size_t n_;
  std::unique_ptr<Plans> plans_;
};

}  // namespace prosody::audio
