// Imported characters kept on disk for the next process. A farm task, or the next `prosody render`
// of the same file, reads what the import made instead of importing again: for the VALID avatar the
// import (meshopt and WebP decoding, accessor reads, the sparse morph rows) is 0.44 s of the 1.06 s
// a 0.5 s line costs.
//
// Keyed by the file's bytes (FNV-1a, 64 bits) and by this program's build (its executable's size and
// modification time), so an edited character or a rebuilt Prosody imports afresh. Only files that
// carry everything they use are kept (GLB and VRM without external buffers or images: a texture
// beside a .gltf could change under the same key). A cache file is written beside its final name and
// renamed, so a reader sees a whole one or none; one that does not read back (truncated, another
// format) is ignored and replaced. The folder: $PROSODY_CACHE_DIR, else $XDG_CACHE_HOME/prosody, else
// ~/.cache/prosody; PROSODY_CACHE_DIR=off turns it off. It is kept under 1 GiB, oldest first out.
// Nothing here fails a render: a folder that cannot be written is no cache.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "jobs/characters/character.h"

namespace prosody::jobs {

// The cache folder in use, or empty when it is off.
std::filesystem::path characterCacheDir();

// The character imported from a file with exactly these bytes by this build, or nothing.
std::optional<Character> cachedCharacter(std::span<const uint8_t> fileBytes);
// Keeps an imported character for cachedCharacter (quietly does nothing where it cannot).
void cacheCharacter(std::span<const uint8_t> fileBytes, const Character& character);

// The byte form the cache keeps; readCharacter returns nothing for bytes that are not one.
std::vector<uint8_t> writeCharacter(const Character& character);
std::optional<Character> readCharacter(std::span<const uint8_t> bytes);

}  // namespace prosody::jobs
