#include "jobs/characters/character_cache.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <iterator>
#include <optional>
#include <type_traits>

#include "jobs/base/files.h"
#include "jobs/base/fnv.h"

namespace prosody::jobs {
namespace {

constexpr char kMagic[8] = {'P', 'R', 'O', 'S', 'C', 'H', 'R', '1'};
constexpr uintmax_t kCacheBytes = uintmax_t(1) << 30;

// Plain values and arrays of them, in this machine's byte order (the key holds this build).
class Writer {
 public:
  template <typename T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    out.insert(out.end(), p, p + sizeof(T));
  }
  template <typename T>
  void put(const std::vector<T>& v) {
    put(uint64_t(v.size()));
    if constexpr (std::is_trivially_copyable_v<T>) {
      if (v.empty()) return;
      const auto* p = reinterpret_cast<const uint8_t*>(v.data());
      out.insert(out.end(), p, p + v.size() * sizeof(T));
    } else {
      for (const T& e : v) put(e);
    }
  }
  void put(const std::string& s) {
    put(uint64_t(s.size()));
    out.insert(out.end(), s.begin(), s.end());
  }
  void put(const std::vector<bool>&) = delete;
  std::vector<uint8_t> out;
};

class Reader {
 public:
  explicit Reader(std::span<const uint8_t> in) : in_(in) {}
  bool ok() const { return ok_; }
  bool done() const { return ok_ && at_ == in_.size(); }
  template <typename T>
  void get(T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (!take(sizeof(T))) return;
    std::memcpy(&v, in_.data() + at_ - sizeof(T), sizeof(T));
  }
  template <typename T>
  void get(std::vector<T>& v) {
    uint64_t n = 0;
    get(n);
    // No count past what is left (each element takes a byte at least): a bad file cannot allocate much.
    if (!ok_ || n > in_.size() - at_) return fail();
    if constexpr (std::is_trivially_copyable_v<T>) {
      if (n > (in_.size() - at_) / sizeof(T) || !take(size_t(n) * sizeof(T))) return fail();
      v.resize(size_t(n));
      if (n > 0) std::memcpy(v.data(), in_.data() + at_ - size_t(n) * sizeof(T), size_t(n) * sizeof(T));
    } else {
      v.resize(size_t(n));
      for (T& e : v) get(e);
    }
  }
  void get(std::string& s) {
    uint64_t n = 0;
    get(n);
    if (!ok_ || n > in_.size() - at_ || !take(size_t(n))) return fail();
    s.assign(reinterpret_cast<const char*>(in_.data() + at_ - size_t(n)), size_t(n));
  }

 private:
  bool take(size_t n) {
    if (!ok_ || n > in_.size() - at_) {
      fail();
      return false;
    }
    at_ += n;
    return true;
  }
  void fail() { ok_ = false; }
  std::span<const uint8_t> in_;
  size_t at_ = 0;
  bool ok_ = true;
};

// A field added to these without a place in fields() below would come back from the cache empty:
// the sizes (x86-64, libstdc++) make the build stop here instead. Add the field there, then here.
static_assert(sizeof(void*) != 8 || sizeof(Character) == 432, "Character changed: keep fields() in step");
static_assert(sizeof(void*) != 8 || sizeof(Primitive) == 384, "Primitive changed: keep fields() in step");
static_assert(sizeof(void*) != 8 || sizeof(MaterialInfo) == 96, "MaterialInfo changed: keep fields() in step");
static_assert(sizeof(void*) != 8 || sizeof(render::TextureData) == 40, "TextureData changed: keep fields() in step");
static_assert(sizeof(void*) != 8 || sizeof(anim::Skeleton) == 72, "Skeleton changed: keep fields() in step");

// Every field of a character, in one order for both directions.
template <typename IO, typename C>
void fields(IO& io, C& c) {
  auto each = [&](auto&... v) {
    if constexpr (std::is_same_v<IO, Writer>) (io.put(v), ...);
    else (io.get(v), ...);
  };
  each(c.source, c.skeleton.names, c.skeleton.parents, c.skeleton.rest, c.isSkinJoint, c.jointNode);
  uint64_t skins = c.skins.size(), primitives = c.primitives.size(), textures = c.textures.size(), expressions = c.expressions.size(),
           materials = c.materials.size(), humanoid = c.declaredHumanoid.size();
  each(skins, primitives, textures, expressions, materials, humanoid);
  if constexpr (std::is_same_v<IO, Reader>) {
    // Counts bounded by the bytes left happen per vector; these lists are read element by element.
    if (!io.ok() || skins > (1u << 20) || primitives > (1u << 20) || textures > (1u << 20) || expressions > (1u << 20) ||
        materials > (1u << 20) || humanoid > (1u << 20))
      return;
    c.skins.resize(skins);
    c.primitives.resize(primitives);
    c.textures.resize(textures);
    c.expressions.resize(expressions);
    c.materials.resize(materials);
    c.declaredHumanoid.resize(humanoid);
  }
  for (auto& s : c.skins) each(s.joints, s.inverseBind);
  for (auto& p : c.primitives)
    each(p.name, p.node, p.skin, p.positions, p.normals, p.uvs, p.joints, p.weights, p.indices, p.morphCount, p.morphVertices,
         p.morphPositions, p.morphNormals, p.morphChannels, p.colors, p.baseColor, p.roughness, p.texture, p.alphaMode, p.alphaCutoff,
         p.unlit, p.doubleSided, p.uvTransform);
  for (auto& t : c.textures) each(t.width, t.height, t.rgba, t.srgb);
  for (auto& e : c.expressions) each(e.name, e.binds);
  for (auto& m : c.materials) each(m.name, m.alphaMode, m.doubleSided, m.textured, m.extensions);
  for (auto& [name, joint] : c.declaredHumanoid) each(name, joint);
  each(c.morphChannels, c.boundsMin, c.boundsMax, c.warnings, c.lookRangeDegrees, c.extensionsUsed, c.extensionsRequired);
}

// This build: the executable's size and modification time (a rebuild changes them).
std::string buildKey() {
  struct stat st {};
  if (::stat("/proc/self/exe", &st) != 0) return {};
  return std::to_string(st.st_size) + "." + std::to_string(st.st_mtim.tv_sec) + "." + std::to_string(st.st_mtim.tv_nsec);
}

std::filesystem::path entryFor(std::span<const uint8_t> bytes) {
  const std::filesystem::path dir = characterCacheDir();
  const std::string build = buildKey();
  if (dir.empty() || build.empty()) return {};
  Fnv h;
  h.add(bytes.data(), bytes.size());
  h.add(build);
  return dir / ("character-" + h.hex() + ".bin");
}

// Oldest first out until the folder's character files are under kCacheBytes.
void trim(const std::filesystem::path& dir) {
  std::error_code ec;
  std::vector<std::pair<std::filesystem::file_time_type, std::filesystem::path>> files;
  uintmax_t total = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.path().filename().string().rfind("character-", 0) != 0 || !e.is_regular_file(ec)) continue;
    total += e.file_size(ec);
    files.emplace_back(e.last_write_time(ec), e.path());
  }
  std::sort(files.begin(), files.end());
  for (const auto& [when, path] : files) {
    if (total <= kCacheBytes) break;
    const uintmax_t size = std::filesystem::file_size(path, ec);
    if (std::filesystem::remove(path, ec)) total -= size;
  }
}

}  // namespace

std::filesystem::path characterCacheDir() {
  if (const char* dir = std::getenv("PROSODY_CACHE_DIR"); dir && *dir) {
    if (std::string(dir) == "off") return {};
    return std::filesystem::path(dir);
  }
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg) return std::filesystem::path(xdg) / "prosody";
  if (const char* home = std::getenv("HOME"); home && *home) return std::filesystem::path(home) / ".cache" / "prosody";
  return {};
}

std::vector<uint8_t> writeCharacter(const Character& character) {
  Writer w;
  w.out.insert(w.out.end(), std::begin(kMagic), std::end(kMagic));
  fields(w, character);
  return std::move(w.out);
}

std::optional<Character> readCharacter(std::span<const uint8_t> bytes) {
  if (bytes.size() < sizeof(kMagic) || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) return std::nullopt;
  Reader r(bytes.subspan(sizeof(kMagic)));
  Character c;
  fields(r, c);
  if (!r.done()) return std::nullopt;
  return c;
}

std::optional<Character> cachedCharacter(std::span<const uint8_t> fileBytes) {
  const std::filesystem::path entry = entryFor(fileBytes);
  if (entry.empty()) return std::nullopt;
  // Mapped, not read: the bytes are copied once, into the character's own arrays.
  const int fd = ::open(entry.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::nullopt;
  struct stat st {};
  void* map = ::fstat(fd, &st) == 0 && st.st_size > 0 && S_ISREG(st.st_mode) ? ::mmap(nullptr, size_t(st.st_size), PROT_READ, MAP_PRIVATE, fd, 0) : MAP_FAILED;
  ::close(fd);
  if (map == MAP_FAILED) return std::nullopt;
  std::optional<Character> c = readCharacter(std::span<const uint8_t>(static_cast<const uint8_t*>(map), size_t(st.st_size)));
  ::munmap(map, size_t(st.st_size));
  return c;
}

void cacheCharacter(std::span<const uint8_t> fileBytes, const Character& character) {
  const std::filesystem::path entry = entryFor(fileBytes);
  if (entry.empty()) return;
  try {
    std::error_code ec;
    std::filesystem::create_directories(entry.parent_path(), ec);
    const std::vector<uint8_t> bytes = writeCharacter(character);
    writeFileAtomically(entry, bytes.data(), bytes.size());
    trim(entry.parent_path());
  } catch (const std::exception&) {
    // A full disk or a read-only home: no cache, the render goes on.
  }
}

}  // namespace prosody::jobs
