// libprosody_imaging.so: the OpenImageIO side of jobs/imaging.h. Self-contained: it links
// OpenImageIO and nothing of Prosody's, so loading it costs only what OpenImageIO costs.
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>

#include "jobs/imaging.h"

namespace prosody::jobs::imaging {
namespace {

// Writes through OpenImageIO into memory: its PNG writer does not report a failed write to a
// file, so the caller writes the bytes and checks every call.
std::string encode(const std::string& name, const OIIO::ImageSpec& spec, OIIO::TypeDesc format, const void* pixels,
                   OIIO::stride_t xstride, OIIO::stride_t ystride, std::vector<unsigned char>& out) {
  out.clear();
  auto writer = OIIO::ImageOutput::create(name);
  if (!writer) return "OpenImageIO cannot write " + name;
  OIIO::Filesystem::IOVecOutput memory(out);
  if (!writer->supports("ioproxy") || !writer->set_ioproxy(&memory)) return "OpenImageIO cannot encode " + name + " in memory";
  if (!writer->open(name, spec) || !writer->write_image(format, pixels, xstride, ystride) || !writer->close()) {
    const std::string why = writer->geterror();
    return why.empty() ? "OpenImageIO failed to encode " + name : why;
  }
  return "";
}

class OiioSurface final : public Surface {
 public:
  OiioSurface(int w, int h, Color background) : buf_(OIIO::ImageSpec(w, h, 3, OIIO::TypeDesc::FLOAT)) {
    OIIO::ImageBufAlgo::fill(buf_, {background[0], background[1], background[2]});
  }
  OiioSurface(int w, int h, uint8_t* rgba) : buf_(OIIO::ImageSpec(w, h, 4, OIIO::TypeDesc::UINT8), rgba) {}

  void rect(int x0, int y0, int x1, int y1, Color c, float alpha) override {
    const OIIO::ROI roi(x0, x1, y0, y1);
    if (alpha >= 1.0f) {
      OIIO::ImageBufAlgo::fill(buf_, {c[0], c[1], c[2], 1.0f}, roi);
      return;
    }
    // A translucent box behind burn-in text: mix the colour in.
    for (OIIO::ImageBuf::Iterator<float> p(buf_, roi); !p.done(); ++p)
      for (int ch = 0; ch < 3; ++ch) p[ch] = p[ch] * (1.0f - alpha) + c[size_t(ch)] * alpha;
  }
  void line(int x0, int y0, int x1, int y1, Color c) override {
    OIIO::ImageBufAlgo::render_line(buf_, x0, y0, x1, y1, {c[0], c[1], c[2], 1.0f});
  }
  bool text(int x, int y, const std::string& s, int size, const char* font, Color c) override {
    return OIIO::ImageBufAlgo::render_text(buf_, x, y, s, size, font, {c[0], c[1], c[2], 1.0f});
  }
  void paste(int x, int y, const uint8_t* rgba, int w, int h) override {
    OIIO::ImageBuf src(OIIO::ImageSpec(w, h, 4, OIIO::TypeDesc::UINT8), const_cast<uint8_t*>(rgba));
    OIIO::ImageBufAlgo::paste(buf_, x, y, 0, 0, src, OIIO::ROI(0, w, 0, h, 0, 1, 0, std::min(3, buf_.nchannels())));
  }
  std::string encodePng(std::vector<unsigned char>& out) override {
    // 8-bit RGB: the float surface quantised, a wrapped RGBA8 one without its (opaque) alpha.
    const OIIO::ImageSpec& own = buf_.spec();
    OIIO::ImageSpec spec(own.width, own.height, 3, OIIO::TypeDesc::UINT8);
    spec.attribute("oiio:ColorSpace", "sRGB");
    std::vector<uint8_t> rgb(size_t(own.width) * own.height * 3);
    if (!buf_.get_pixels(OIIO::ROI(0, own.width, 0, own.height, 0, 1, 0, 3), OIIO::TypeDesc::UINT8, rgb.data()))
      return buf_.geterror();
    return encode("image.png", spec, OIIO::TypeDesc::UINT8, rgb.data(), 3, OIIO::stride_t(own.width) * 3, out);
  }

 private:
  OIIO::ImageBuf buf_;
};

std::string encodeFrame(bool exr, uint32_t w, uint32_t h, const std::byte* pixels, std::vector<unsigned char>& out) {
  OIIO::ImageSpec spec(int(w), int(h), exr ? 4 : 3, exr ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::UINT8);
  if (exr) {
    spec.attribute("compression", "zip");  // lossless; ~37 ms per 720p frame on 2 cores (environment.md)
    spec.attribute("oiio:ColorSpace", "Linear");
  } else {
    spec.attribute("oiio:ColorSpace", "sRGB");
  }
  spec.attribute("Software", "Prosody");
  // OpenImageIO stamps EXRs with the wall clock unless DateTime is set; empty leaves it out, so the
  // same job writes byte-identical frames.
  spec.attribute("DateTime", "");
  const OIIO::stride_t pixelBytes = exr ? 8 : 4;  // PNG drops the opaque alpha of RGBA8 input
  return encode(exr ? "frame.exr" : "frame.png", spec, exr ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::UINT8, pixels, pixelBytes,
                pixelBytes * OIIO::stride_t(w), out);
}

const Api kApi{kApiVersion, [](int w, int h, Color background) -> Surface* { return new OiioSurface(w, h, background); },
               [](int w, int h, uint8_t* rgba) -> Surface* { return new OiioSurface(w, h, rgba); }, encodeFrame};

}  // namespace
}  // namespace prosody::jobs::imaging

extern "C" __attribute__((visibility("default"))) const prosody::jobs::imaging::Api* prosody_imaging_api() {
  return &prosody::jobs::imaging::kApi;
}
