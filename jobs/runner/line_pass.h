// The passes of a line, shared by render_line.cpp (the line: checks, decode, plan, then a pass per
// pixel format) and render_pass.cpp (a pass: its renderers taking turns, its sinks, the frames).
// Internal to the runner.
#pragma once

#include <array>
#include <chrono>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include "jobs/base/timecode.h"
#include "jobs/media/output.h"
#include "jobs/runner/render_line.h"
#include "renderer/renderer.h"

namespace prosody::jobs::line {

using Clock = std::chrono::steady_clock;
inline double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// The line's name in files and burn-ins: its job id, or the audio's (or reference's) stem.
std::string lineName(const RenderRequest& req);


// The outputs a request asks for, in one render pass per pixel format: [0] sRGB (video, PNG),
// [1] linear half floats (EXR). GLBs need no pass.
struct LineOutputs {
  std::vector<OutputTarget> targets;
  std::array<std::vector<OutputTarget>, 2> passes;
  Timecode start;
  size_t firstPass() const { return passes[0].empty() ? 1 : 0; }
};

// The renderer's options for pass 0 (sRGB: video, PNG) or 1 (linear half floats: EXR).
render::RendererOptions passOptions(const RenderRequest& req, const LineOutputs& outputs, size_t pass);
// Whether a line of `frames` frames gets two renderers taking turns, and whether `first`'s device
// is one that gains from it.
bool wantsTwoRenderers(const RenderRequest& req, uint32_t frames);
bool takesTurns(uint32_t renderers, const render::Renderer& first);

// The first pass's renderer, started while the line is decoded and planned.
using EarlyRenderer = std::future<std::unique_ptr<render::Renderer>>;

// What every pass of a line shares once the line is planned.
struct LineFrames {
  const RenderRequest& req;
  const LineOutputs& outputs;
  const Character& character;
  const anim::Performance& performance;
  const render::Camera& camera;
  const render::Stage& stage;
  const DecodedAudio& audio;
  uint32_t frameCount = 0;
  Review* review = nullptr;  // with a reference: the sRGB outputs get the composed review frame
  uint32_t totalFrames = 0, framesDone = 0;  // over all passes, for progress
  std::vector<std::vector<uint32_t>> triangles;  // per primitive, those some frame shows; empty: all
};

// One pass: every frame posed and submitted to a renderer, then collected, composed and written on
// the writer thread while the next renders. Adds its times and the renderers' messages to `result`.
void renderPass(LineFrames& line, size_t pass, EarlyRenderer& early, EarlyRenderer& second, RenderResult& result);

}  // namespace prosody::jobs::line
