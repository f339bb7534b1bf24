// Pictures without OpenImageIO at start-up. OpenImageIO pulls in some 120 shared libraries (GDAL,
// OpenCV, DICOM, camera raw ...) whose loading and static constructors cost about 0.5 s of every
// process, more than a short line takes to render. So everything that draws or encodes images lives
// in a module, libprosody_imaging.so, loaded on first use: a render to MP4 never loads it; an EXR or
// PNG sequence, a burn-in, a review sheet or a timeline does. No OpenImageIO type crosses this
// header; the module and its callers are built from the same sources, so the C++ ABI is shared.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace prosody::jobs::imaging {

using Color = std::array<float, 3>;  // display (sRGB) values 0..1

// A drawing surface: float RGB of its own, or someone else's RGBA8 pixels.
class Surface {
 public:
  virtual ~Surface() = default;
  // Fills [x0, x1) x [y0, y1) (already clipped to the surface), mixing the colour in with alpha < 1.
  virtual void rect(int x0, int y0, int x1, int y1, Color c, float alpha) = 0;
  virtual void line(int x0, int y0, int x1, int y1, Color c) = 0;
  // False when the font cannot be found (nothing is drawn).
  virtual bool text(int x, int y, const std::string& s, int size, const char* font, Color c) = 0;
  // Copies RGBA8 pixels (w x h) in at (x, y).
  virtual void paste(int x, int y, const uint8_t* rgba, int w, int h) = 0;
  // The surface as an 8-bit PNG file's bytes in `out`; "" or why it failed.
  virtual std::string encodePng(std::vector<unsigned char>& out) = 0;
};

// What a sequence frame says about itself besides its pixels (EXR attributes, PNG text chunks).
struct FrameInfo {
  bool exr = false;              // RGBA half linear -> zip EXR; else RGBA8 sRGB -> PNG
  bool alpha = false;            // PNG: keep the alpha channel (RGBA); EXR always has it
  int64_t fpsNum = 0, fpsDen = 1;  // framesPerSecond (EXR); 0: none
  bool hasTimecode = false;
  uint32_t timecode = 0;           // SMPTE time-and-flags word (EXR timeCode)
  bool hasChromaticities = false;
  std::array<float, 8> chromaticities{};  // red, green, blue primaries and white point, CIE xy
  std::string colorSpace;                 // OpenImageIO's oiio:ColorSpace name; "": Linear (EXR) or sRGB (PNG)
  // EXR pixels arrive scene-linear Rec.709; written as they are (0), converted to ACEScg (1, OpenColorIO's
  // built-in AP1 <-> linear Rec.709 transform, Bradford-adapted) or sRGB-encoded (2). Alpha is kept.
  int exrEncoding = 0;
  std::string owner, comments;            // EXR owner and comments; PNG Copyright and Description
  std::string colorInteropId;             // EXR colorInteropID (the Color Interop Forum's name); "": none
  std::string dateTime;                   // "YYYY:MM:DD HH:MM:SS" (EXR capDate, PNG creation time); "": none
};

constexpr uint32_t kApiVersion = 3;

struct Api {
  uint32_t version = kApiVersion;
  Surface* (*newSurface)(int w, int h, Color background);  // the caller owns the surface
  Surface* (*wrapSurface)(int w, int h, uint8_t* rgba);     // rgba must outlive the surface
  // One frame as a file's bytes in `out` (see FrameInfo). No wall-clock stamp, so the same pixels
  // give the same bytes. "" or the error.
  std::string (*encodeFrame)(const FrameInfo& info, uint32_t w, uint32_t h, const std::byte* pixels, std::vector<unsigned char>& out);
};

// The module's functions, loading it on first use (thread-safe). Throws Error(Exit::Software)
// naming the module and the loader's reason when it cannot be loaded.
const Api& api();

}  // namespace prosody::jobs::imaging

// The one symbol the module exports.
extern "C" const prosody::jobs::imaging::Api* prosody_imaging_api();
