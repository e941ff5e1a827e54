// Minimal unpickler for torch.save's data.pkl (internal to dlsd_net).
//
// Builds a tree of PyObj from pickle protocols 0-4 opcodes that torch.save and plain Python
// containers use. It never executes anything: globals are recorded by name. Known constructors
// (collections.OrderedDict, torch._utils._rebuild_tensor_v2, torch._utils._rebuild_parameter)
// are interpreted; any other call becomes an opaque Object, which is fine outside the state_dict.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace dlsd::net::detail {

enum class PyType { None, Bool, Int, Float, Str, Bytes, List, Tuple, Dict, Global, Object, Storage, Tensor };

struct PyObj;
using Py = std::shared_ptr<PyObj>;

struct PyObj {
  PyType type = PyType::None;
  bool b = false;
  int64_t i = 0;  // Int; Storage: numel; Tensor: storage offset
  double f = 0;
  std::string s;                        // Str, Bytes; Global: "module.name"; Storage: key
  std::string dtype;                    // Storage: storage class name, e.g. "FloatStorage"
  std::vector<Py> items;                // List, Tuple; Object: call arguments; Tensor: {storage}
  std::vector<std::pair<Py, Py>> dict;  // Dict (insertion order); Object: SETITEMS content
  Py callable;                          // Object: the Global that was called
  std::vector<int64_t> sizes, strides;  // Tensor

  const char* type_name() const;
  // Dict lookup by string key (nullptr when absent or not a dict).
  const PyObj* get(const std::string& key) const;
};

// The result of unpickling: the root object plus every object created, so that destruction is
// flat (no deep recursion on hostile nesting, no leak on reference cycles).
class Pickle {
 public:
  Pickle() = default;
  Pickle(const Pickle&) = delete;
  Pickle& operator=(const Pickle&) = delete;
  Pickle(Pickle&&) = default;
  Pickle& operator=(Pickle&&) = default;
  ~Pickle();
  const PyObj& root() const { return *root_; }
  // Every storage referenced by a persistent id (torch's legacy format needs their types).
  std::vector<const PyObj*> storages() const;

 private:
  friend Pickle unpickle(std::span<const uint8_t>, const std::string&, size_t*);
  Py root_;
  std::vector<Py> arena_;
};

// Unpickles `bytes` (the content of data.pkl). Throws dlsd::Error(Input) starting with `source`
// and naming the opcode and offset on malformed or unsupported input. With `consumed`, bytes may
// continue after the STOP opcode (a stream of pickles) and *consumed receives the pickle's length.
Pickle unpickle(std::span<const uint8_t> bytes, const std::string& source, size_t* consumed = nullptr);

}  // namespace dlsd::net::detail
