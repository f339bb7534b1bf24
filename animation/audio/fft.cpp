#include "animation/audio/fft.h"

#include <cassert>
#include <cstdlib>

#include <kiss_fftr.h>

namespace prosody::audio {

static_assert(sizeof(kiss_fft_cpx) == sizeof(std::complex<float>), "kiss_fft_cpx must be two floats");

struct RealFft::Plans {
  kiss_fftr_cfg forward = nullptr;
  kiss_fftr_cfg inverse = nullptr;
  ~Plans() {
    kiss_fftr_free(forward);
    kiss_fftr_free(inverse);
  }
};

RealFft::RealFft(size_t n) : n_(n), plans_(std::make_unique<Plans>()) {
  assert(n >= 2 && n % 2 == 0);
  plans_->forward = kiss_fftr_alloc(static_cast<int>(n), 0, nullptr, nullptr);
  plans_->inverse = kiss_fftr_alloc(static_cast<int>(n), 1, nullptr, nullptr);
  if (!plans_->forward || !plans_->inverse) std::abort();  // out of memory for a few kB
}

RealFft::~RealFft() = default;

void RealFft::forward(std::span<const float> in, std::span<std::complex<float>> out) const {
  assert(in.size() == n_ && out.size() == n_ / 2 + 1);
  kiss_fftr(plans_->forward, in.data(), reinterpret_cast<kiss_fft_cpx*>(out.data()));
}

void RealFft::inverse(std::span<const std::complex<float>> in, std::span<float> out) const {
  assert(in.size() == n_ / 2 + 1 && out.size() == n_);
  kiss_fftri(plans_->inverse, reinterpret_cast<const kiss_fft_cpx*>(in.data()), out.data());
}

}  // namespace prosody::audio
