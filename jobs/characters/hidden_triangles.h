// The triangles no frame of a line shows: those inside a closed part of the same character in
// every frame's pose, found from the line's own poses before its first frame is drawn.
//
// Characters built of overlapping parts (the mannequin's capsules: a shoulder's end inside the
// chest, a sleeve's inside the shoulder, the neck's ends in the chest and the head, the hips' top in
// the abdomen) rasterise those hidden ends on every frame, and with 4x MSAA llvmpipe 22.3 shades each
// of their fragments before the depth test throws it away. A line's frames are known before the
// first is drawn (the plan), so the renderer can leave out what none of them shows
// (Renderer::setTriangles); the pixels are those of drawing every triangle (but see the last
// paragraph).
//
// The test, per frame, on the skinned positions the vertex shader computes: a part (triangles
// connected through shared positions) is a host when it is a closed, outward-facing surface in an
// opaque material, without morph targets. A triangle of another part is hidden in a frame when
// its three corners lie more than `margin` behind the plane of every face of a host. Why that is
// enough, however the skinning bends the host: behind every face's plane, every face subtends a
// non-negative solid angle, so the host's winding number there is at least 1; the region is an
// intersection of half-spaces, so the whole triangle is in it; a ray from the camera (outside the
// character) to any point of the triangle enters the host through a front face nearer the camera,
// which is drawn, or hidden in turn in another host, which the ray entered nearer still. The
// margin (1 mm on a 1.8 m figure) is orders beyond the float differences between this skinning and
// the shader's and the depth buffer's resolution, so every sample's depth test rejects a hidden
// fragment whatever the draw order.
//
// Cheaply, frame after frame: each host is seen in the frame of the joint it follows most (its
// anchor), where the vertices bound to that joint alone never move. A triangle found inside at the
// first frame keeps, per block of 32 of the host's faces, how far behind their planes it lay; in a
// later frame, if its corners have moved less (in the host's frame) than that gap minus the most
// the block's vertices moved, no face can have crossed it on the straight way from there (so the
// winding number is unchanged) and it is still inside, by the rest of the gap, with no plane
// tested; otherwise the planes are tested as above. On JFK's line 99% of the mannequin's
// triangle-frames pass that way.
//
// One exception to "the same pixels", in the other direction: a hidden triangle seen edge-on covers
// a sliver of a pixel, and drawing every triangle can show a sample of it (llvmpipe interpolating
// depth across a triangle of almost no screen area, most likely, puts it in front of the surface
// that hides it); leaving it out does not. Seen once: JFK's first 2 s at 97x61, frame 29, one
// pixel (0.008 in linear blue) from a 0.004 px^2 sliver of the chest 18 mm inside the abdomen.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <limits>
#include <span>
#include <unordered_map>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

#include "animation/performance.h"
#include "animation/skeleton.h"
#include "jobs/characters/character.h"

namespace prosody::jobs {

class HiddenTriangles {
 public:
  // Finds the character's parts and hosts (welding, components, closedness; about 10 ms for the
  // mannequin's 16k vertices).
  // margin: metres; 0 takes 1/1800 of the rest pose's height (1 mm on a 1.8 m figure).
  explicit HiddenTriangles(const Character& character, float margin = 0.0f);

  size_t hostCount() const { return hosts_.size(); }

  // One frame's pose: one local transform per skeleton joint (as CharacterInstance::pose takes).
  // The first call finds, for each triangle, the hosts it lies in; later ones keep only those
  // triangles that lie in one of them again.
  void observe(std::span<const anim::Transform> local);

  // Triangles hidden in every frame observed so far (none before the first).
  size_t hiddenCount() const;
  // A primitive's indices without the triangles hidden in every frame observed, in their order.
  std::vector<uint32_t> visibleIndices(size_t primitive) const;

 private:
  static constexpr int64_t kNoAnchor = std::numeric_limits<int64_t>::min();
  static constexpr size_t kClusterFaces = 32;  // faces per cluster: a capsule's ring, or part of one
  static constexpr size_t kPlaneBlock = kClusterFaces;  // planes tested at once: a cluster's
  static constexpr uint32_t kOutside = ~0u;
  struct Part {
    uint32_t primitive = 0;
    std::vector<uint32_t> triangles;  // triangle numbers within the primitive
    std::vector<uint32_t> faces;      // those whose corners are three welded points (the rest have no area)
    bool host = false;
    bool candidate = true;  // no morph target moves it
  };
  // A corner of a triangle inside a host: where it was at the first frame (host frame), how far it
  // has moved from there this frame.
  struct Tracked {
    uint32_t primitive = 0, vertex = 0;
    glm::vec3 first{0.0f};
    bool fixed = false;  // bound to the host's anchor alone: never moves in its frame
    uint32_t frame = 0;
    float moved = 0.0f;
  };
  // A host, seen in the frame of the joint it follows most (its anchor), where most of it is still.
  struct Host {
    uint32_t part = 0;
    int64_t anchor = 0;                              // anchorOf's key of that joint
    std::vector<bool> fixed;                         // per vertex of its primitive: bound to the anchor alone
    std::vector<uint32_t> moving;                    // its other vertices
    std::vector<glm::vec3> snapshot;                 // where they were at the first frame (host frame)
    std::vector<std::vector<uint32_t>> clusterMoving;  // per kClusterFaces faces: their moving vertices (into `moving`)
    std::vector<uint32_t> movingClusters;            // the clusters with any
    std::vector<Tracked> points;                     // the corners of the triangles inside it
    std::unordered_map<uint64_t, uint32_t> pointIndex;  // (primitive, vertex) -> points, at the first frame
    // This frame:
    uint32_t frame = 0, planesFrame = 0;
    glm::mat4 toHost{1.0f};     // world to host frame
    float margin = 0.0f;        // the world margin, as a distance in the host frame
    std::vector<float> drift;   // per moving cluster: how far its vertices moved since the first frame
    float maxDrift = 0.0f;      // the most of them
    std::vector<float> soa;     // per face's plane (host frame), padded to whole kPlaneBlocks: all normals' x, then y, z, then the offsets
  };
  // A triangle inside a host at the first frame: its corners (Host::points) and the least
  // distance they lay behind the planes of the host's still clusters and, per moving cluster,
  // behind that cluster's planes.
  struct Enclosure {
    uint32_t host = 0;
    std::array<uint32_t, 3> points{};
    float stillSlack = 0.0f;
    float movingSlack = 0.0f;  // the least of `slack`
    std::vector<float> slack;
  };
  struct Candidate {
    uint32_t primitive = 0, triangle = 0;
    std::vector<Enclosure> in;  // the last one it lay in first
  };

  void addHost(uint32_t part);
  glm::vec3 skinned(uint32_t primitive, uint32_t vertex);
  int64_t anchorOf(uint32_t primitive, uint32_t vertex) const;  // the one joint a vertex follows, or kNoAnchor
  glm::vec3 inHostFrame(const Host& host, uint32_t primitive, uint32_t vertex);
  Host& hostThisFrame(uint32_t index);
  void planesThisFrame(Host& host);
  bool slackOfPoint(Host& host, glm::vec3 x, std::span<float> slack);
  bool allBehind(Host& host, const std::array<glm::vec3, 3>& corners);
  uint32_t track(Host& host, uint32_t primitive, uint32_t vertex, glm::vec3 first);
  float moved(Host& host, uint32_t point);
  std::vector<std::pair<glm::vec3, glm::vec3>> partBoxes();
  void findCandidates();  // the first frame's work: every part against every host whose box meets it
  bool stillInside(Candidate& triangle, Enclosure& enclosure);

  const Character* character_;
  float margin_;
  std::vector<Part> parts_;
  std::vector<Host> hosts_;
  std::vector<Candidate> candidates_;  // after the first frame: the triangles hidden so far
  uint32_t frame_ = 0;                 // frames observed
  std::vector<glm::mat4> model_;
  std::vector<std::vector<glm::mat4>> palettes_;  // per skin
  std::vector<std::vector<glm::vec3>> positions_;  // per primitive: skinned this frame where stamped
  std::vector<std::vector<uint32_t>> stamps_;
};

// The triangles some frame of a line shows, per primitive (HiddenTriangles over the pose of every
// frame, 0 to frames - 1), for CharacterInstance::showTriangles; empty when none is hidden in all,
// or when `stop` (if given) turns true on the way (about 0.5 ms a frame for the mannequin).
std::vector<std::vector<uint32_t>> shownTriangles(const Character& character, const anim::Performance& performance, uint32_t frames,
                                                  const std::atomic<bool>* stop = nullptr);

}  // namespace prosody::jobs
