// A small drawing surface: filled rectangles, lines and text in DejaVu Sans (Debian's
// fonts-dejavu-core), for the timeline, the review sheet and the burn-ins. The drawing is
// OpenImageIO's ImageBufAlgo, in the image module (jobs/media/imaging.h) that is loaded on first use.
#pragma once

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "jobs/base/error.h"
#include "jobs/base/files.h"
#include "jobs/media/imaging.h"
#include "jobs/media/output.h"

namespace prosody::jobs {

using Color = imaging::Color;

class Canvas {
 public:
  static constexpr const char* kFont = "DejaVuSans";

  // An image of its own, float RGB, filled with `background`.
  Canvas(int w, int h, Color background) : surface_(imaging::api().newSurface(w, h, background)), width_(w), height_(h) {}
  // Drawing onto someone else's RGBA8 pixels (a video frame), which must outlive the canvas.
  Canvas(int w, int h, uint8_t* rgba) : surface_(imaging::api().wrapSurface(w, h, rgba)), width_(w), height_(h) {}

  int width() const { return width_; }
  int height() const { return height_; }

  void rect(int x0, int y0, int x1, int y1, Color c, float alpha = 1.0f) {
    x0 = std::clamp(x0, 0, width_), x1 = std::clamp(x1, 0, width_), y0 = std::clamp(y0, 0, height_), y1 = std::clamp(y1, 0, height_);
    if (x1 <= x0 || y1 <= y0) return;
    surface_->rect(x0, y0, x1, y1, c, alpha);
  }
  void line(int x0, int y0, int x1, int y1, Color c) { surface_->line(x0, y0, x1, y1, c); }
  void text(int x, int y, const std::string& s, int size, Color c) {
    if (textOk_) textOk_ = surface_->text(x, y, s, size, kFont, c);
  }
  // Copies RGBA8 pixels (w x h) in at (x, y).
  void paste(int x, int y, const uint8_t* rgba, int w, int h) { surface_->paste(x, y, rgba, w, h); }
  bool textOk() const { return textOk_; }

  // As an 8-bit PNG, written beside the destination and renamed into place.
  void writePng(const std::filesystem::path& path) {
    std::vector<unsigned char> encoded;
    const std::string failed = surface_->encodePng(encoded);
    if (!failed.empty()) throw Error(Exit::Software, path.string() + ": " + failed);
    const std::filesystem::path temp = temporaryBeside(path);
    try {
      writeFileChecked(temp, encoded.data(), encoded.size());
    } catch (const Error& e) {  // named by the destination, not the temporary file
      std::error_code ec;
      std::filesystem::remove(temp, ec);
      const std::string why = e.what();
      throw Error(e.code(), path.string() + why.substr(std::min(why.size(), temp.string().size())));
    }
    syncPath(temp);
    std::error_code ec;
    std::filesystem::rename(temp, path, ec);
    if (ec) {
      std::filesystem::remove(temp, ec);
      throw Error(Exit::IoErr, path.string() + ": cannot move into place (" + ec.message() + ")");
    }
    if (!textOk_) std::fprintf(stderr, "prosody: note: no %s font found, %s has no labels (apt-get install fonts-dejavu-core)\n", kFont, path.string().c_str());
  }

 private:
  std::unique_ptr<imaging::Surface> surface_;
  int width_, height_;
  bool textOk_ = true;
};

}  // namespace prosody::jobs
