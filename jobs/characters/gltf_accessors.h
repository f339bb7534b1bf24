// Reads glTF accessors into plain arrays with every bound checked: buffer views inside buffers,
// elements inside views, sparse indices inside the accessor. Integer components are converted as
// glTF 2.0 section 3.11 says (normalized or not, for KHR_mesh_quantization).
#pragma once

#include <string>
#include <vector>

#include <tiny_gltf.h>

namespace prosody::jobs {

class AccessorReader {
 public:
  AccessorReader(const tinygltf::Model& model, const std::string& file) : model_(model), file_(file) {}

  // Values as floats, count * components of them. pointer: JSON pointer of the reference, for
  // messages ("/meshes/0/primitives/0/attributes/POSITION"). components: expected per element.
  std::vector<float> floats(int accessor, const std::string& pointer, int components) const;
  // Unsigned integer data (indices, joints); rejects float and signed component types.
  std::vector<uint32_t> uints(int accessor, const std::string& pointer, int components) const;
  // Element count of an accessor, after checking the reference.
  size_t count(int accessor, const std::string& pointer) const;
  // Every check read() makes, without reading: type, component type, normalisation, alignment,
  // the elements inside their buffer view, sparse indices and values inside theirs. For accessors
  // nothing reads, which a file must still get right (the glTF validator's ACCESSOR_* errors).
  void validate(int accessor, const std::string& pointer) const;

 private:
  const uint8_t* viewBytes(int view, size_t offset, size_t stride, size_t count, size_t elementBytes, const std::string& where) const;
  const tinygltf::Accessor& get(int accessor, const std::string& pointer) const;
  std::vector<double> read(const tinygltf::Accessor& a, const std::string& pointer, int components, bool asInteger) const;

  const tinygltf::Model& model_;
  const std::string& file_;
};

}  // namespace prosody::jobs
