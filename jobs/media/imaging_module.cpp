// libprosody_imaging.so: the OpenImageIO side of jobs/imaging.h. Self-contained: it links
// OpenImageIO and nothing of Prosody's, so loading it costs only what OpenImageIO costs.
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <OpenColorIO/OpenColorIO.h>
#include <Imath/half.h>

#include <algorithm>
#include <cstring>

#include "jobs/media/imaging.h"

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

// Scene-linear Rec.709 RGBA halves -> the EXR's encoding, through OpenColorIO's CPU processor (built
// once per encoding; OpenColorIO caches processors and is thread-safe). Returns "" or the error.
std::string convertColors(int encoding, uint32_t w, uint32_t h, const std::byte* pixels, std::vector<Imath::half>& out) {
  namespace OCIO = OCIO_NAMESPACE;
  static const auto processorFor = [](int e) -> OCIO::ConstCPUProcessorRcPtr {
    OCIO::ConstConfigRcPtr config = OCIO::Config::CreateRaw();
    OCIO::ConstTransformRcPtr transform;
    if (e == 1) {  // linear Rec.709 -> ACEScg: the inverse of ACES' AP1 -> linear Rec.709 (Bradford D60 <-> D65)
      auto t = OCIO::BuiltinTransform::Create();
      t->setStyle("UTILITY - ACES-AP1_to_LINEAR-REC709_BFD");
      t->setDirection(OCIO::TRANSFORM_DIR_INVERSE);
      transform = t;
    } else {  // linear -> sRGB's piecewise curve (IEC 61966-2-1): exponent 2.4, offset 0.055, inverted
      auto t = OCIO::ExponentWithLinearTransform::Create();
      t->setGamma({2.4, 2.4, 2.4, 1.0});
      t->setOffset({0.055, 0.055, 0.055, 0.0});
      t->setDirection(OCIO::TRANSFORM_DIR_INVERSE);
      transform = t;
    }
    // Half in, half out: OpenColorIO converts inside its own loop, no float copy of the frame.
    return config->getProcessor(transform)->getOptimizedCPUProcessor(OCIO::BIT_DEPTH_F16, OCIO::BIT_DEPTH_F16, OCIO::OPTIMIZATION_DEFAULT);
  };
  try {
    static const OCIO::ConstCPUProcessorRcPtr acescg = processorFor(1), srgb = processorFor(2);
    const size_t n = size_t(w) * h * 4;
    out.resize(n);
    std::memcpy(out.data(), pixels, n * sizeof(Imath::half));
    OCIO::PackedImageDesc image(out.data(), long(w), long(h), OCIO::CHANNEL_ORDERING_RGBA, OCIO::BIT_DEPTH_F16, 2, 8, 8 * ptrdiff_t(w));
    (encoding == 1 ? acescg : srgb)->apply(image);
  } catch (const std::exception& e) {
    return std::string("OpenColorIO: ") + e.what();
  }
  return "";
}

std::string encodeFrame(const FrameInfo& info, uint32_t w, uint32_t h, const std::byte* pixels, std::vector<unsigned char>& out) {
  const bool exr = info.exr;
  OIIO::ImageSpec spec(int(w), int(h), exr || info.alpha ? 4 : 3, exr ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::UINT8);
  if (exr) {
    spec.attribute("compression", "zip");  // lossless; ~37 ms per 720p frame on 2 cores (environment.md)
    spec.attribute("oiio:ColorSpace", info.colorSpace.empty() ? "Linear" : info.colorSpace);
    // OpenEXR's standard attributes, under the names OpenImageIO maps to them.
    if (info.fpsNum > 0) {
      const int rate[2] = {int(info.fpsNum), int(info.fpsDen)};
      spec.attribute("framesPerSecond", OIIO::TypeRational, rate);  // OpenEXR's rational type
    }
    if (info.hasTimecode) {
      const unsigned int tc[2] = {info.timecode, 0u};
      spec.attribute("smpte:TimeCode", OIIO::TypeTimeCode, tc);  // timeCode
    }
    if (info.hasChromaticities) spec.attribute("chromaticities", OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, 8), info.chromaticities.data());  // the chromaticities type
    // OpenImageIO 2.4 keeps oiio:ColorSpace out of the file (its reader calls every EXR "Linear"):
    // the encoding is named by the Color Interop Forum's colorInteropID, which OpenEXR 3.4 and
    // OpenImageIO 3 read, beside the chromaticities and the comments.
    if (!info.colorInteropId.empty()) spec.attribute("colorInteropID", info.colorInteropId);
  } else {
    spec.attribute("oiio:ColorSpace", info.colorSpace.empty() ? "sRGB" : info.colorSpace);
    if (info.alpha) spec.attribute("oiio:UnassociatedAlpha", 1);  // PNG's alpha is straight, as its spec says
  }
  if (!info.owner.empty()) spec.attribute("Copyright", info.owner);             // EXR owner
  if (!info.comments.empty()) spec.attribute("ImageDescription", info.comments);  // EXR comments
  spec.attribute("Software", "Prosody");
  // OpenImageIO stamps EXRs with the wall clock unless DateTime is set: the caller's date (the
  // source's, never the clock), so the same job writes byte-identical frames.
  spec.attribute("DateTime", info.dateTime);
  const OIIO::stride_t pixelBytes = exr ? 8 : 4;  // PNG drops the opaque alpha of RGBA8 input unless asked to keep it
  if (exr && info.exrEncoding != 0) {
    thread_local std::vector<Imath::half> converted;
    if (std::string failed = convertColors(info.exrEncoding, w, h, pixels, converted); !failed.empty()) return failed;
    return encode("frame.exr", spec, OIIO::TypeDesc::HALF, converted.data(), 8, 8 * OIIO::stride_t(w), out);
  }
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
