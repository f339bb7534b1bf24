// A small drawing surface over OpenImageIO's ImageBufAlgo: filled rectangles, lines and text in
// DejaVu Sans (Debian's fonts-dejavu-core), for the timeline, the review sheet and the burn-ins.
#pragma once

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <string>

#include "jobs/error.h"
#include "jobs/output.h"

namespace prosody::jobs {

using Color = std::array<float, 3>;  // display (sRGB) values 0..1

class Canvas {
 public:
  static constexpr const char* kFont = "DejaVuSans";

  // An image of its own, float RGB, filled with `background`.
  Canvas(int w, int h, Color background) : buf_(OIIO::ImageSpec(w, h, 3, OIIO::TypeDesc::FLOAT)), width_(w), height_(h) {
    OIIO::ImageBufAlgo::fill(buf_, {background[0], background[1], background[2]});
  }
  // Drawing onto someone else's RGBA8 pixels (a video frame), which must outlive the canvas.
  Canvas(int w, int h, uint8_t* rgba) : buf_(OIIO::ImageSpec(w, h, 4, OIIO::TypeDesc::UINT8), rgba), width_(w), height_(h) {}

  int width() const { return width_; }
  int height() const { return height_; }
  OIIO::ImageBuf& image() { return buf_; }

  void rect(int x0, int y0, int x1, int y1, Color c, float alpha = 1.0f) {
    x0 = std::clamp(x0, 0, width_), x1 = std::clamp(x1, 0, width_), y0 = std::clamp(y0, 0, height_), y1 = std::clamp(y1, 0, height_);
    if (x1 <= x0 || y1 <= y0) return;
    const OIIO::ROI roi(x0, x1, y0, y1);
    if (alpha >= 1.0f) {
      OIIO::ImageBufAlgo::fill(buf_, {c[0], c[1], c[2], 1.0f}, roi);
      return;
    }
    // A translucent box behind burn-in text: mix the colour in.
    for (OIIO::ImageBuf::Iterator<float> p(buf_, roi); !p.done(); ++p)
      for (int ch = 0; ch < 3; ++ch) p[ch] = p[ch] * (1.0f - alpha) + c[size_t(ch)] * alpha;
  }
  void line(int x0, int y0, int x1, int y1, Color c) { OIIO::ImageBufAlgo::render_line(buf_, x0, y0, x1, y1, {c[0], c[1], c[2], 1.0f}); }
  void text(int x, int y, const std::string& s, int size, Color c) {
    if (textOk_) textOk_ = OIIO::ImageBufAlgo::render_text(buf_, x, y, s, size, kFont, {c[0], c[1], c[2], 1.0f});
  }
  // Copies RGBA8 pixels (w x h) in at (x, y).
  void paste(int x, int y, const uint8_t* rgba, int w, int h) {
    OIIO::ImageBuf src(OIIO::ImageSpec(w, h, 4, OIIO::TypeDesc::UINT8), const_cast<uint8_t*>(rgba));
    OIIO::ImageBufAlgo::paste(buf_, x, y, 0, 0, src, OIIO::ROI(0, w, 0, h, 0, 1, 0, std::min(3, buf_.nchannels())));
  }
  bool textOk() const { return textOk_; }

  // As an 8-bit PNG, written beside the destination and renamed into place.
  void writePng(const std::filesystem::path& path) {
    const std::filesystem::path temp = temporaryBeside(path);
    if (!buf_.write(temp.string(), OIIO::TypeDesc::UINT8, "png")) {
      std::error_code ec;
      std::filesystem::remove(temp, ec);
      throw Error(Exit::IoErr, path.string() + ": " + buf_.geterror());
    }
    syncPath(temp);
    std::error_code ec;
    std::filesystem::rename(temp, path, ec);
    if (ec) throw Error(Exit::IoErr, path.string() + ": cannot move into place (" + ec.message() + ")");
    if (!textOk_) std::fprintf(stderr, "prosody: note: no %s font found, %s has no labels (apt-get install fonts-dejavu-core)\n", kFont, path.string().c_str());
  }

 private:
  OIIO::ImageBuf buf_;
  int width_, height_;
  bool textOk_ = true;
};

}  // namespace prosody::jobs
