#include "jobs/media/image_quality.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace prosody::jobs {

double srgbToLinear(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }
double linearToSrgb(double l) { return l <= 0.0031308 ? l * 12.92 : 1.055 * std::pow(l, 1.0 / 2.4) - 0.055; }

std::vector<std::byte> downscale2x(std::span<const std::byte> big, uint32_t w, uint32_t h) {
  std::vector<std::byte> out(size_t(w) * h * 4);
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x)
      for (int c = 0; c < 4; ++c) {
        double sum = 0.0;
        for (uint32_t dy = 0; dy < 2; ++dy)
          for (uint32_t dx = 0; dx < 2; ++dx) {
            const double v = double(big[((size_t(2 * y + dy) * 2 * w) + 2 * x + dx) * 4 + c]) / 255.0;
            sum += c == 3 ? v : srgbToLinear(v);
          }
        const double mean = sum / 4.0;
        out[(size_t(y) * w + x) * 4 + c] = std::byte(uint8_t(std::lround(std::clamp(c == 3 ? mean : linearToSrgb(mean), 0.0, 1.0) * 255.0)));
      }
  return out;
}

ImagePsnr imagePsnr(std::span<const std::byte> image, std::span<const std::byte> reference, uint32_t w, uint32_t h) {
  double all = 0.0, edges = 0.0;
  size_t edgeCount = 0;
  auto at = [&](uint32_t x, uint32_t y, int c) { return int(reference[(size_t(y) * w + x) * 4 + c]); };
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      bool edge = false;
      for (int c = 0; c < 3 && !edge; ++c) {
        int lo = 255, hi = 0;
        for (uint32_t yy = y ? y - 1 : 0; yy <= std::min(h - 1, y + 1); ++yy)
          for (uint32_t xx = x ? x - 1 : 0; xx <= std::min(w - 1, x + 1); ++xx) lo = std::min(lo, at(xx, yy, c)), hi = std::max(hi, at(xx, yy, c));
        edge = hi - lo > 24;
      }
      double e = 0.0;
      for (int c = 0; c < 3; ++c) {
        const double d = double(image[(size_t(y) * w + x) * 4 + c]) - double(at(x, y, c));
        e += d * d;
      }
      all += e;
      if (edge) edges += e, ++edgeCount;
    }
  auto db = [](double sumSq, size_t n) { return sumSq <= 0.0 ? 99.0 : 10.0 * std::log10(255.0 * 255.0 / (sumSq / double(n * 3))); };
  return {db(all, size_t(w) * h), edgeCount ? db(edges, edgeCount) : 99.0, edgeCount};
}

std::vector<std::byte> sideBySideCrops(std::span<const std::span<const std::byte>> images, uint32_t w, uint32_t x0, uint32_t y0, uint32_t cw,
                                       uint32_t ch, uint32_t zoom, uint32_t gap) {
  const uint32_t outW = sideBySideWidth(images.size(), cw, zoom, gap), outH = ch * zoom;
  std::vector<std::byte> out(size_t(outW) * outH * 4);
  for (size_t p = 0; p < out.size(); p += 4) out[p] = out[p + 1] = out[p + 2] = std::byte(26), out[p + 3] = std::byte(255);
  for (size_t i = 0; i < images.size(); ++i)
    for (uint32_t y = 0; y < outH; ++y)
      for (uint32_t x = 0; x < cw * zoom; ++x)
        for (int c = 0; c < 4; ++c)
          out[(size_t(y) * outW + i * (cw * zoom + gap) + x) * 4 + c] = images[i][((size_t(y0 + y / zoom) * w) + x0 + x / zoom) * 4 + c];
  return out;
}

void convertCoverage(std::span<const std::byte> in, std::span<std::byte> out, AlphaConvention convention) {
  static const std::array<double, 256> linear = [] {
    std::array<double, 256> t{};
    for (int i = 0; i < 256; ++i) t[size_t(i)] = srgbToLinear(i / 255.0);
    return t;
  }();
  for (size_t p = 0; p + 3 < in.size() && p + 3 < out.size(); p += 4) {
    const auto a = uint8_t(in[p + 3]);
    if (a == 255 || a == 0) {  // opaque, or nothing there: already both conventions
      for (size_t c = 0; c < 4; ++c) out[p + c] = a ? in[p + c] : std::byte{0};
      continue;
    }
    const double alpha = a / 255.0;
    for (size_t c = 0; c < 3; ++c) {
      const double straight = linearToSrgb(std::min(1.0, linear[size_t(uint8_t(in[p + c]))] / alpha));
      const double v = convention == AlphaConvention::Straight ? straight : straight * alpha;
      out[p + c] = std::byte(uint8_t(std::lround(std::clamp(v, 0.0, 1.0) * 255.0)));
    }
    out[p + 3] = in[p + 3];
  }
}

std::vector<uint8_t> shrinkRgba8(const uint8_t* src, uint32_t w, uint32_t h, uint32_t tw, uint32_t th) {
  std::vector<uint8_t> out(size_t(tw) * th * 4, 255);
  if (w == 0 || h == 0) return out;  // nothing to sample
  for (uint32_t y = 0; y < th; ++y)
    for (uint32_t x = 0; x < tw; ++x) {
      const uint32_t x0 = x * w / tw, x1 = std::max(x0 + 1, (x + 1) * w / tw), y0 = y * h / th, y1 = std::max(y0 + 1, (y + 1) * h / th);
      uint32_t sum[3] = {0, 0, 0}, n = 0;
      for (uint32_t yy = y0; yy < y1; ++yy)
        for (uint32_t xx = x0; xx < x1; ++xx, ++n)
          for (int c = 0; c < 3; ++c) sum[c] += src[(size_t(yy) * w + xx) * 4 + size_t(c)];
      for (int c = 0; c < 3; ++c) out[(size_t(y) * tw + x) * 4 + size_t(c)] = uint8_t(sum[c] / std::max(n, 1u));
    }
  return out;
}

}  // namespace prosody::jobs
