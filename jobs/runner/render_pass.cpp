// One pass of a line: its renderers taking turns, its sinks, and every frame posed, rendered,
// collected, composed and written while the next renders (jobs/runner/line_pass.h).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <deque>

#include "jobs/base/error.h"
#include "jobs/base/files.h"
#include "jobs/base/fnv.h"
#include "jobs/base/stop.h"
#include "jobs/media/image_quality.h"
#include "jobs/media/imaging.h"
#include "jobs/runner/frame_pipeline.h"
#include "jobs/runner/line_pass.h"

namespace prosody::jobs::line {
namespace {

// The renderer of a pass: the bake's (kept across lines), the one started early, or a new one.
struct PassRenderer {
  std::unique_ptr<render::Renderer> own;
  std::unique_ptr<CharacterInstance> ownInstance;
  render::Renderer* renderer = nullptr;
  CharacterInstance* instance = nullptr;
};
PassRenderer rendererFor(const LineFrames& line, size_t pass, EarlyRenderer& early) {
  PassRenderer r;
  const render::RendererOptions options = passOptions(line.req, line.outputs, pass);
  try {
    if (line.req.context) {
      std::tie(r.renderer, r.instance) = line.req.context->renderer(options, line.character);
    } else {
      r.own = pass == line.outputs.firstPass() && early.valid() ? early.get() : std::make_unique<render::Renderer>(options);
      r.ownInstance = std::make_unique<CharacterInstance>(line.character, *r.own);
      r.renderer = r.own.get();
      r.instance = r.ownInstance.get();
    }
  } catch (const render::RenderError& e) {
    throw Error(e.deviceLost() ? Exit::TempFail : Exit::Unavailable, std::string("renderer: ") + e.what());
  }
  return r;
}

std::vector<std::unique_ptr<FrameSink>> openSinks(const LineFrames& line, size_t pass, uint32_t width, uint32_t height) {
  const RenderRequest& req = line.req;
  std::vector<std::unique_ptr<FrameSink>> sinks;
  for (const OutputTarget& t : line.outputs.passes[pass]) {
    if (t.kind == OutputKind::Mp4 || t.kind == OutputKind::Mov)
      sinks.push_back(openMp4(t.path, VideoSettings{width, height, req.fps, req.x264Preset, 18, t.kind == OutputKind::Mov, req.transparent, line.outputs.start},
                              line.audio));
    else
      sinks.push_back(openSequence(t, width, height, line.frameCount,
                                   SequenceSettings{req.fps, line.outputs.start, req.transparent, req.colorSpace, lineName(req), &line.audio}));
  }
  return sinks;
}

// PROSODY_FRAME_HASHES=DIR records, per frame, an FNV-1a hash of the rendered pixels (before any
// review composition or encoding) and one of the pose handed to the renderer (joint transforms
// and morph weights) in DIR/<line>.framehashes ("frame pixels pose"), to tell an animation, a
// renderer and an encoder difference apart when two renders of a line disagree.
struct FrameHashes {
  const char* dir = nullptr;
  std::string text;
  std::string pose(std::span<const anim::Transform> local, std::span<const float> weights) const {
    if (!dir) return {};
    Fnv h;
    h.add(local.data(), local.size() * sizeof(anim::Transform));
    h.add(weights.data(), weights.size() * sizeof(float));
    return h.hex();
  }
  void add(uint32_t f, std::span<const std::byte> pixels, const std::string& poseHash) {
    if (!dir) return;
    Fnv h;
    h.add(pixels.data(), pixels.size());
    text += std::to_string(f) + " " + h.hex() + " " + poseHash + "\n";
  }
  void write(const std::string& name) const {
    if (dir && *dir) writeFileAtomically(std::filesystem::path(dir) / (name + ".framehashes"), text.data(), text.size());
  }
};

// The thumbnail: the middle frame as the sRGB outputs get it, box-filtered to 160 pixels wide.
struct Thumbnail {
  uint32_t width = 160, height = 0;
  std::vector<uint8_t> pixels;
  void write(const std::filesystem::path& path) const {
    if (pixels.empty()) return;
    try {  // the image module may be absent: a video needs none, and the page does without
      std::vector<unsigned char> png;
      if (imaging::api().encodeFrame(imaging::FrameInfo{}, width, height, reinterpret_cast<const std::byte*>(pixels.data()), png).empty())
        writeFileAtomically(path, png.data(), png.size());
    } catch (const Error&) {
    }
  }
};

// The renderers of a pass, taking turns frame by frame: the first, and a second from the bake's
// context or the one started beside the first, which joins at the frame it is ready. A second that
// does not start leaves the line on one, with a warning.
class TurnTakers {
 public:
  TurnTakers(LineFrames& line, size_t pass, EarlyRenderer& early, EarlyRenderer& second, RenderResult& result) : line_(line), result_(result) {
    const RenderRequest& req = line.req;
    renderers_.push_back(rendererFor(line, pass, early));
    renderers_.front().instance->showTriangles(line.triangles);  // a bake's renderer may still hold the last line's
    validationBefore_.push_back(first().validationMessages());
    if (req.context && wantsTwoRenderers(req, line.frameCount) && takesTurns(req.renderers, first())) {
      PassRenderer next;
      try {
        std::tie(next.renderer, next.instance) = req.context->renderer(passOptions(req, line.outputs, pass), line.character, 1);
        join(std::move(next));
      } catch (const render::RenderError& e) {
        noSecond(e);
      }
    }
    pending_ = pass == line.outputs.firstPass() && second.valid() ? &second : nullptr;
  }
  render::Renderer& first() { return *renderers_.front().renderer; }
  size_t size() const { return renderers_.size(); }
  PassRenderer& operator[](size_t i) { return renderers_[i]; }  // the vector grows when a second joins: hold no reference into it
  // The renderer started early joins once it is ready; the frame loop asks before each frame.
  void joinWhenReady() {
    if (!pending_ || pending_->wait_for(std::chrono::seconds(0)) != std::future_status::ready) return;
    PassRenderer next;
    try {
      next.own = pending_->get();
    } catch (const std::exception& e) {
      noSecond(e);
    }
    pending_ = nullptr;
    if (!next.own) return;
    next.ownInstance = std::make_unique<CharacterInstance>(line_.character, *next.own);
    next.renderer = next.own.get();
    next.instance = next.ownInstance.get();
    join(std::move(next));
  }
  // The validation layer's messages since the pass began.
  uint32_t validationMessages() const {
    uint32_t n = 0;
    for (size_t i = 0; i < renderers_.size(); ++i) n += renderers_[i].renderer->validationMessages() - validationBefore_[i];
    return n;
  }

 private:
  void join(PassRenderer&& next) {
    next.instance->showTriangles(line_.triangles);
    validationBefore_.push_back(next.renderer->validationMessages());
    renderers_.push_back(std::move(next));
  }
  void noSecond(const std::exception& e) {
    result_.warnings.push_back(std::string("a second renderer did not start (") + e.what() + "); the line renders on one");
  }
  LineFrames& line_;
  RenderResult& result_;
  std::vector<PassRenderer> renderers_;
  std::vector<uint32_t> validationBefore_;
  EarlyRenderer* pending_ = nullptr;
};

// The writer's side of a pass: each collected frame composed (with a review) and written to every
// sink, or, for H.264 alone, the renderer's Y'CbCr planes handed over as they are; a buffer then
// holds the planes and, behind them where a thumbnail is wanted, the RGBA of the one frame it is
// made from.
struct PassWriter {
  Review* review = nullptr;  // the first pass only: EXR keeps the render alone
  uint32_t width = 0, height = 0;
  std::vector<std::unique_ptr<FrameSink>> sinks;
  render::PlaneLayout planes;
  bool byPlanes = false;
  bool wantThumbnail = false;
  uint32_t thumbnailFrame = 0;
  Thumbnail thumbnail;

  PassWriter(LineFrames& line, size_t pass, render::Renderer& first) {
    review = pass == 0 ? line.review : nullptr;
    width = review ? review->width() : line.req.width;
    height = review ? review->height() : line.req.height;
    sinks = openSinks(line, pass, width, height);
    wantThumbnail = pass == 0 && !line.req.thumbnail.empty();
    thumbnail = Thumbnail{160, std::max<uint32_t>(2, uint32_t(std::lround(160.0 * height / width)) & ~1u), {}};
    planes = first.planeLayout();
    byPlanes = planes.bytes != 0 && std::all_of(sinks.begin(), sinks.end(), [](const auto& s) { return s->takesPlanes(); });
    thumbnailFrame = line.frameCount / 2;
  }
  size_t bufferBytes(const render::Renderer& first) const {
    return byPlanes ? planes.bytes + (wantThumbnail ? first.frameBytes() : 0) : first.frameBytes();
  }
  void write(uint32_t f, std::span<const std::byte> buffer) {
    std::span<const std::byte> out = buffer;
    if (byPlanes) {
      const Yuv420Frame yuv{buffer.data(), buffer.data() + planes.cbOffset, buffer.data() + planes.crOffset, planes.yStride, planes.cStride};
      for (auto& sink : sinks) sink->writePlanes(f, yuv);
      out = buffer.subspan(planes.bytes);
    } else {
      if (review) out = review->compose(f, buffer);
      for (auto& sink : sinks) sink->write(f, out);
    }
    if (wantThumbnail && f == thumbnailFrame)
      thumbnail.pixels = shrinkRgba8(reinterpret_cast<const uint8_t*>(out.data()), width, height, thumbnail.width, thumbnail.height);
  }
  // Collects a renderer's oldest frame into the writer's buffer.
  void collect(render::Renderer& r, uint32_t frame, std::span<std::byte> pixels) const {
    if (!byPlanes)
      r.collect(pixels);
    else
      r.collect(wantThumbnail && frame == thumbnailFrame ? pixels.subspan(planes.bytes) : std::span<std::byte>(), pixels.first(planes.bytes));
  }
};

Error renderError(const render::RenderError& e) {
  return Error(e.deviceLost() ? Exit::TempFail : Exit::Software, std::string("renderer: ") + e.what());
}

}  // namespace

// Three buffers in flight. With two renderers they take turns, one frame in flight each; one alone
// keeps render::kMaxFramesInFlight.
void renderPass(LineFrames& line, size_t pass, EarlyRenderer& early, EarlyRenderer& second, RenderResult& result) {
  const RenderRequest& req = line.req;
  TurnTakers renderers(line, pass, early, second, result);
  PassWriter writer(line, pass, renderers.first());
  result.device = renderers.first().device().name;
  FrameHashes hashes{pass == 0 ? std::getenv("PROSODY_FRAME_HASHES") : nullptr, {}};
  FramePipeline pipeline(3, writer.bufferBytes(renderers.first()), [&](uint32_t f, std::span<const std::byte> buffer) {
    const Clock::time_point t1 = Clock::now();
    writer.write(f, buffer);
    result.writeSeconds += since(t1);
    if (req.progress) req.progress(++line.framesDone, line.totalFrames);
  });
  std::vector<anim::Transform> local(line.character.skeleton.size());
  std::vector<float> weights(line.character.morphChannels.size());
  anim::Performance::Scratch scratch;
  struct InFlight {
    uint32_t frame = 0;
    size_t renderer = 0;
    std::string pose;  // its hash, for PROSODY_FRAME_HASHES
  };
  std::deque<InFlight> inFlight;  // in frame order
  // The oldest frame in flight, collected straight into the writer's buffer.
  auto collectOldest = [&] {
    const InFlight oldest = inFlight.front();
    inFlight.pop_front();
    const std::span<std::byte> pixels = pipeline.acquire();
    const Clock::time_point t0 = Clock::now();
    try {
      writer.collect(*renderers[oldest.renderer].renderer, oldest.frame, pixels);
    } catch (const render::RenderError& e) {
      throw renderError(e);
    }
    result.renderSeconds += since(t0);
    hashes.add(oldest.frame, pixels, oldest.pose);
    pipeline.submit(oldest.frame);
  };
  size_t next = 0;  // the renderer whose turn it is
  const Clock::time_point firstFrame = Clock::now();
  for (uint32_t f = 0; f < line.frameCount; ++f) {
    if (stopRequested()) throw Error(Exit::TempFail, req.outputs.front() + ": interrupted at frame " + std::to_string(f) + "; nothing written");
    line.performance.evaluate(f, local, weights, scratch);
    if (writer.review) writer.review->posed(f, local);
    renderers.joinWhenReady();
    const uint32_t depth = renderers.size() > 1 ? 1 : render::kMaxFramesInFlight;
    PassRenderer& turn = renderers[next];
    while (turn.renderer->framesInFlight() >= depth) collectOldest();
    const Clock::time_point t0 = Clock::now();
    try {
      turn.renderer->submit(line.camera, line.stage, turn.instance->pose(local, weights));
    } catch (const render::RenderError& e) {
      throw renderError(e);
    }
    result.renderSeconds += since(t0);
    inFlight.push_back({f, next, hashes.pose(local, weights)});
    next = (next + 1) % renderers.size();
  }
  while (!inFlight.empty()) collectOldest();
  pipeline.finish();
  result.framesSeconds += since(firstFrame);
  hashes.write(lineName(req));
  const Clock::time_point t2 = Clock::now();
  for (auto& sink : writer.sinks) sink->finish();
  writer.thumbnail.write(req.thumbnail);
  result.writeSeconds += since(t2);
  result.renderers = std::max(result.renderers, uint32_t(renderers.size()));
  result.validationMessages += renderers.validationMessages();
}


}  // namespace prosody::jobs::line
