// Image comparison for antialiasing quality (`prosody bench --aa-quality` and its test): a 2x2
// area downscale in linear light, and PSNR over all pixels and over edge pixels. And the box filter
// that makes thumbnails (review sheets, the bake's page).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace prosody::jobs {

// The sRGB transfer function (IEC 61966-2-1), exact, on values 0..1.
double srgbToLinear(double encoded);
double linearToSrgb(double linear);

// The renderer's sRGB pixels over transparent black hold sRGB(alpha * colour): the MSAA resolve
// averages coverage in linear light. Straight gives sRGB(colour) with its alpha (PNG's convention),
// PremultipliedEncoded alpha * sRGB(colour) (what ProRes 4444 readers assume). Same size as `in`.
enum class AlphaConvention { Straight, PremultipliedEncoded };
void convertCoverage(std::span<const std::byte> in, std::span<std::byte> out, AlphaConvention convention);

// Box-filtered copy of RGBA8 pixels (w x h) at another size (tw x th), alpha 255.
std::vector<uint8_t> shrinkRgba8(const uint8_t* src, uint32_t w, uint32_t h, uint32_t tw, uint32_t th);

// RGBA8 sRGB pixels of a (2w x 2h) image, each 2x2 block averaged in linear light (alpha as is).
std::vector<std::byte> downscale2x(std::span<const std::byte> big, uint32_t w, uint32_t h);

struct ImagePsnr {
  double all = 0.0;    // dB over every pixel's RGB
  double edges = 0.0;  // dB over edge pixels only
  size_t edgePixels = 0;
};

// RGB PSNR of `image` against `reference` (both RGBA8, w x h). Edge pixels are those whose 3x3
// neighbourhood in the reference spans more than 24 of 255 levels in some channel: silhouettes and
// the borders between parts, where antialiasing shows.
ImagePsnr imagePsnr(std::span<const std::byte> image, std::span<const std::byte> reference, uint32_t w, uint32_t h);

// Crops of the same rectangle (x0, y0, cw x ch) of several RGBA8 images of width w, magnified
// `zoom` times (nearest) and set side by side with a `gap` of dark grey: an RGBA8 image of
// (n * cw * zoom + (n - 1) * gap) x (ch * zoom) pixels.
std::vector<std::byte> sideBySideCrops(std::span<const std::span<const std::byte>> images, uint32_t w, uint32_t x0, uint32_t y0, uint32_t cw,
                                       uint32_t ch, uint32_t zoom, uint32_t gap);
inline uint32_t sideBySideWidth(size_t n, uint32_t cw, uint32_t zoom, uint32_t gap) { return uint32_t(n) * cw * zoom + uint32_t(n - 1) * gap; }

}  // namespace prosody::jobs
