// Inputs that cannot hang or exhaust the process: files are checked to be regular files before they
// are opened (a FIFO with no writer blocks open() forever, a device such as /dev/zero never ends),
// text inputs are read whole up to a size limit, and JSON is refused past a nesting depth before any
// recursive code sees it (tinygltf's value conversion and nlohmann's copies recurse per level).
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>

namespace prosody::jobs {

// Far above any real job, parameter file, map or transcript (the largest shared job is 8 KB).
inline constexpr size_t kMaxTextInput = size_t(64) << 20;
// glTF nests 6-8 levels (/meshes/0/primitives/0/targets/0/POSITION), a job file 4-6; extras and
// params may nest further. 128 leaves room for any of them and bounds the recursion far below the
// stack (20,000 levels crashed tinygltf, 10,000 under AddressSanitizer).
inline constexpr int kMaxJsonDepth = 128;

// Throws Error(NoInput) unless `path` names a regular file (symbolic links followed), with one line:
// "<path>: no such <what>" or "<path>: is a FIFO; the <what> must be a regular file" (a folder, a
// device, a socket); `what` names the input ("job file", "audio file").
void requireRegularFile(const std::filesystem::path& path, const std::string& what);

// The whole of a text input after requireRegularFile; Error(DataErr) "<path>: more than N bytes, the
// most a <what> may hold" past maxBytes, Error(IoErr) for a read error.
std::string readInputFile(const std::filesystem::path& path, const std::string& what, size_t maxBytes = kMaxTextInput);

// The byte offset of the first '[' or '{' (outside strings) that opens a level deeper than
// maxDepth, or std::string_view::npos. A scan, not a parse: malformed text is left to the parser.
size_t jsonNestingBeyond(std::string_view text, int maxDepth = kMaxJsonDepth);

// Error(DataErr) "<file>: byte N: JSON nested deeper than 128 levels of arrays and objects" if so.
void checkJsonDepth(std::string_view text, const std::string& file, int maxDepth = kMaxJsonDepth);

}  // namespace prosody::jobs
