#include "jobs/characters/gltf_accessors.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "jobs/base/error.h"

namespace prosody::jobs {
namespace {

int componentSize(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;
  }
}

double decode(const uint8_t* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, p, 4); return f; }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? *p / 255.0 : *p;
    case TINYGLTF_COMPONENT_TYPE_BYTE: { int8_t v; std::memcpy(&v, p, 1); return normalized ? std::max(v / 127.0, -1.0) : v; }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t v; std::memcpy(&v, p, 2); return normalized ? v / 65535.0 : v; }
    case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t v; std::memcpy(&v, p, 2); return normalized ? std::max(v / 32767.0, -1.0) : v; }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t v; std::memcpy(&v, p, 4); return v; }
    default: return 0.0;
  }
}

}  // namespace

const tinygltf::Accessor& AccessorReader::get(int accessor, const std::string& pointer) const {
  if (accessor < 0 || accessor >= static_cast<int>(model_.accessors.size()))
    badData(file_, pointer + ": accessor " + std::to_string(accessor) + " does not exist (file has " +
                       std::to_string(model_.accessors.size()) + ") [UNRESOLVED_REFERENCE]");
  return model_.accessors[static_cast<size_t>(accessor)];
}

size_t AccessorReader::count(int accessor, const std::string& pointer) const { return get(accessor, pointer).count; }

const uint8_t* AccessorReader::viewBytes(int viewIndex, size_t offset, size_t stride, size_t count, size_t elemBytes,
                                         const std::string& where) const {
  if (viewIndex < 0 || viewIndex >= static_cast<int>(model_.bufferViews.size()))
    badData(file_, where + ": bufferView " + std::to_string(viewIndex) + " does not exist [UNRESOLVED_REFERENCE]");
  const tinygltf::BufferView& view = model_.bufferViews[static_cast<size_t>(viewIndex)];
  if (view.buffer < 0 || view.buffer >= static_cast<int>(model_.buffers.size()))
    badData(file_, "/bufferViews/" + std::to_string(viewIndex) + ": buffer " + std::to_string(view.buffer) + " does not exist [UNRESOLVED_REFERENCE]");
  const tinygltf::Buffer& buffer = model_.buffers[static_cast<size_t>(view.buffer)];
  if (view.byteOffset > buffer.data.size() || view.byteLength > buffer.data.size() - view.byteOffset)
    badData(file_, "/bufferViews/" + std::to_string(viewIndex) + ": byte range " + std::to_string(view.byteOffset) + "+" +
                       std::to_string(view.byteLength) + " does not fit its buffer of " + std::to_string(buffer.data.size()) + " bytes [BUFFER_VIEW_TOO_LONG]");
  // In this order so that nothing overflows: a count of 2^62 times a stride wraps to a small number.
  const size_t room = offset <= view.byteLength ? view.byteLength - offset : 0;
  const bool fits = offset <= view.byteLength && elemBytes <= room && (stride == 0 || (count - 1) <= (room - elemBytes) / stride);
  if (count > 0 && !fits)
    badData(file_, where + ": " + std::to_string(count) + " elements do not fit bufferView " + std::to_string(viewIndex) + " (" +
                       std::to_string(view.byteLength) + " bytes) [ACCESSOR_TOO_LONG]");
  return buffer.data.data() + view.byteOffset;
}

void AccessorReader::validate(int accessor, const std::string& pointer) const {
  const tinygltf::Accessor& a = get(accessor, pointer);
  const int n = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
  const int size = componentSize(a.componentType);
  if (n <= 0) badData(file_, pointer + "/type: not SCALAR, VEC2, VEC3, VEC4, MAT2, MAT3 or MAT4 [VALUE_NOT_IN_LIST]");
  if (size == 0) badData(file_, pointer + "/componentType: " + std::to_string(a.componentType) + " is not a glTF component type [VALUE_NOT_IN_LIST]");
  if (a.count < 1) badData(file_, pointer + "/count: expected at least 1 [VALUE_NOT_IN_RANGE]");
  if (a.normalized && (size == 4))
    badData(file_, pointer + "/normalized: only (unsigned) byte and short accessors can be normalized [ACCESSOR_NORMALIZED_INVALID]");
  if (a.byteOffset % size_t(size) != 0)
    badData(file_, pointer + "/byteOffset: " + std::to_string(a.byteOffset) + " is not a multiple of the component size " + std::to_string(size) + " [ACCESSOR_OFFSET_ALIGNMENT]");
  const size_t elementBytes = size_t(size) * size_t(n);
  if (a.bufferView >= 0) {
    const size_t stride = a.bufferView < int(model_.bufferViews.size()) && model_.bufferViews[size_t(a.bufferView)].byteStride
                              ? model_.bufferViews[size_t(a.bufferView)].byteStride
                              : elementBytes;
    if (stride < elementBytes) badData(file_, pointer + ": byteStride is smaller than one element [ACCESSOR_SMALL_BYTESTRIDE]");
    viewBytes(a.bufferView, a.byteOffset, stride, a.count, elementBytes, pointer);
  }
  if (a.sparse.isSparse) {
    if (a.sparse.count < 1 || size_t(a.sparse.count) > a.count)
      badData(file_, pointer + "/sparse/count: " + std::to_string(a.sparse.count) + ", expected 1.." + std::to_string(a.count) + " [ACCESSOR_SPARSE_COUNT_OUT_OF_RANGE]");
    const int indexSize = componentSize(a.sparse.indices.componentType);
    if (indexSize == 0 || a.sparse.indices.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT || a.sparse.indices.componentType == TINYGLTF_COMPONENT_TYPE_BYTE ||
        a.sparse.indices.componentType == TINYGLTF_COMPONENT_TYPE_SHORT)
      badData(file_, pointer + "/sparse/indices/componentType: expected an unsigned integer type [VALUE_NOT_IN_LIST]");
    viewBytes(a.sparse.indices.bufferView, size_t(a.sparse.indices.byteOffset), size_t(indexSize), size_t(a.sparse.count), size_t(indexSize),
              pointer + "/sparse/indices");
    viewBytes(a.sparse.values.bufferView, size_t(a.sparse.values.byteOffset), elementBytes, size_t(a.sparse.count), elementBytes,
              pointer + "/sparse/values");
  }
}

std::vector<double> AccessorReader::read(const tinygltf::Accessor& a, const std::string& pointer, int components,
                                         bool asInteger) const {
  const int n = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
  if (n != components)
    badData(file_, pointer + ": accessor has " + std::to_string(n) + " components per element, expected " +
                       std::to_string(components));
  const int size = componentSize(a.componentType);
  if (size == 0) badData(file_, pointer + ": unsupported component type " + std::to_string(a.componentType));
  const size_t elementBytes = size_t(size) * size_t(n);
  std::vector<double> out(a.count * size_t(n), 0.0);


  if (a.bufferView >= 0) {
    if (a.bufferView >= static_cast<int>(model_.bufferViews.size()))
      badData(file_, pointer + ": bufferView " + std::to_string(a.bufferView) + " does not exist [UNRESOLVED_REFERENCE]");
    const tinygltf::BufferView& view = model_.bufferViews[static_cast<size_t>(a.bufferView)];
    const size_t stride = view.byteStride ? view.byteStride : elementBytes;
    if (stride < elementBytes) badData(file_, pointer + ": byteStride is smaller than one element [ACCESSOR_SMALL_BYTESTRIDE]");
    const uint8_t* base = viewBytes(a.bufferView, a.byteOffset, stride, a.count, elementBytes, pointer);
    for (size_t i = 0; i < a.count; ++i) {
      const uint8_t* e = base + a.byteOffset + i * stride;
      for (int c = 0; c < n; ++c) out[i * size_t(n) + size_t(c)] = decode(e + c * size, a.componentType, a.normalized && !asInteger);
    }
  }
  if (a.sparse.isSparse) {
    const size_t sparseCount = static_cast<size_t>(std::max(a.sparse.count, 0));
    const int indexSize = componentSize(a.sparse.indices.componentType);
    if (indexSize == 0 || a.sparse.indices.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT)
      badData(file_, pointer + ": sparse indices have an invalid component type");
    const uint8_t* idx = viewBytes(a.sparse.indices.bufferView, size_t(a.sparse.indices.byteOffset), size_t(indexSize),
                                   sparseCount, size_t(indexSize), pointer + " (sparse indices)");
    const uint8_t* val = viewBytes(a.sparse.values.bufferView, size_t(a.sparse.values.byteOffset), elementBytes, sparseCount,
                                   elementBytes, pointer + " (sparse values)");
    for (size_t s = 0; s < sparseCount; ++s) {
      const auto target = static_cast<size_t>(decode(idx + a.sparse.indices.byteOffset + s * size_t(indexSize),
                                                     a.sparse.indices.componentType, false));
      if (target >= a.count) badData(file_, pointer + ": sparse index " + std::to_string(target) + " is past the accessor's count [ACCESSOR_SPARSE_INDEX_OOB]");
      const uint8_t* e = val + a.sparse.values.byteOffset + s * elementBytes;
      for (int c = 0; c < n; ++c) out[target * size_t(n) + size_t(c)] = decode(e + c * size, a.componentType, a.normalized && !asInteger);
    }
  }
  return out;
}

std::vector<float> AccessorReader::floats(int accessor, const std::string& pointer, int components) const {
  const std::vector<double> v = read(get(accessor, pointer), pointer, components, false);
  std::vector<float> out(v.size());
  for (size_t i = 0; i < v.size(); ++i) {
    out[i] = static_cast<float>(v[i]);
    if (!std::isfinite(out[i])) badData(file_, pointer + ": element " + std::to_string(i / size_t(components)) + " is not finite [ACCESSOR_INVALID_FLOAT]");
  }
  return out;
}

std::vector<uint32_t> AccessorReader::uints(int accessor, const std::string& pointer, int components) const {
  const tinygltf::Accessor& a = get(accessor, pointer);
  if (a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
      a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
    badData(file_, pointer + ": expected unsigned integer components, found type " + std::to_string(a.componentType));
  const std::vector<double> v = read(a, pointer, components, true);
  std::vector<uint32_t> out(v.size());
  for (size_t i = 0; i < v.size(); ++i) out[i] = static_cast<uint32_t>(v[i]);
  return out;
}

}  // namespace prosody::jobs
