// OpenTimelineIO's JSON written the way its own serialiser writes it (keys, schema versions, rates
// as numbers), and CMX 3600 as NLEs read it: one cut event per clip, reel AX with the file named in
// a "FROM CLIP NAME" comment, which Resolve, Premiere and Avid relink by.
#include "jobs/runner/edit_list.h"

#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

namespace prosody::jobs {
namespace {

using json = nlohmann::ordered_json;

json rationalTime(double value, const FrameRate& rate) {
  return {{"OTIO_SCHEMA", "RationalTime.1"}, {"rate", rate.value()}, {"value", value}};
}

json timeRange(int64_t start, int64_t duration, const FrameRate& rate) {
  return {{"OTIO_SCHEMA", "TimeRange.1"}, {"duration", rationalTime(double(duration), rate)}, {"start_time", rationalTime(double(start), rate)}};
}

// A relative URL: the file name with anything outside RFC 3986's unreserved set percent-encoded.
std::string urlOf(const std::string& file) {
  std::string out;
  for (const unsigned char c : file) {
    if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~' || c == '/') {
      out += char(c);
    } else {
      char buf[4];
      std::snprintf(buf, sizeof buf, "%%%02X", c);
      out += buf;
    }
  }
  return out;
}

json track(const std::string& name, const char* kind, std::span<const EditClip> clips) {
  json children = json::array();
  for (const EditClip& c : clips) {
    const FrameRate& rate = c.start.rate;
    children.push_back({{"OTIO_SCHEMA", "Clip.1"},
                        {"effects", json::array()},
                        {"markers", json::array()},
                        {"enabled", true},
                        {"media_reference",
                         {{"OTIO_SCHEMA", "ExternalReference.1"},
                          {"available_range", timeRange(c.start.frame, c.mediaFrames > 0 ? c.mediaFrames : c.frames, rate)},
                          {"metadata", json::object()},
                          {"name", c.media},
                          {"target_url", urlOf(c.media)}}},
                        {"metadata", {{"prosody", {{"line", c.name}, {"startTimecode", c.start.text()}}}}},
                        {"name", c.name},
                        {"source_range", timeRange(c.start.frame + c.sourceIn, c.frames, rate)}});
  }
  return {{"OTIO_SCHEMA", "Track.1"}, {"children", children}, {"effects", json::array()}, {"kind", kind},
          {"markers", json::array()}, {"enabled", true}, {"metadata", json::object()}, {"name", name}, {"source_range", nullptr}};
}

// CMX 3600's channel field for a clip: video alone, A1 and video ("B"), or A1, A2 and video.
const char* channelField(const EditClip& c) { return c.audioChannels <= 0 ? "V" : c.audioChannels == 1 ? "B" : "AA/V"; }

int64_t conformed(const EditClip& c, const FrameRate& to) {  // the clip's length in frames of another rate
  if (c.start.rate == to) return c.frames;
  return std::llround(double(c.frames) / c.start.rate.value() * to.value());
}

}  // namespace

std::string otioTimeline(const std::string& name, std::span<const EditClip> clips, const Timecode& recordStart) {
  const json stack = {{"OTIO_SCHEMA", "Stack.1"},
                      {"children", {track("V1", "Video", clips), track("A1", "Audio", clips)}},
                      {"effects", json::array()},
                      {"markers", json::array()},
                      {"enabled", true},
                      {"metadata", json::object()},
                      {"name", "tracks"},
                      {"source_range", nullptr}};
  const json timeline = {{"OTIO_SCHEMA", "Timeline.1"},
                         {"metadata", {{"prosody", {{"generator", "prosody bake"}}}}},
                         {"name", name},
                         {"global_start_time", rationalTime(double(recordStart.frame), recordStart.rate)},
                         {"tracks", stack}};
  return timeline.dump(2) + "\n";
}

std::string cmx3600Edl(const std::string& title, std::span<const EditClip> clips, const Timecode& recordStart) {
  std::string edl = "TITLE: " + title + "\n";
  edl += std::string("FCM: ") + (recordStart.dropFrame ? "DROP FRAME" : "NON-DROP FRAME") + "\n\n";
  Timecode record = recordStart;
  int event = 1;
  for (const EditClip& c : clips) {
    const int64_t length = conformed(c, recordStart.rate);
    char line[160];
    std::snprintf(line, sizeof line, "%03d  AX       %-4s  C        %s %s %s %s\n", event++, channelField(c), c.start.plus(c.sourceIn).text().c_str(),
                  c.start.plus(c.sourceIn + c.frames).text().c_str(), record.text().c_str(), record.plus(length).text().c_str());
    edl += line;
    edl += "* FROM CLIP NAME: " + c.media + "\n";
    if (!(c.start.rate == recordStart.rate)) edl += "* CLIP RATE: " + c.start.rate.text() + " FPS\n";
    edl += "\n";
    record = record.plus(length);
  }
  return edl;
}

}  // namespace prosody::jobs
