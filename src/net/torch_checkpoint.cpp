// torch.save ZIP layout: <prefix>/data.pkl (pickle protocol 2), <prefix>/data/<key> (raw
// little-endian storages), <prefix>/version, optionally <prefix>/byteorder (facts section 2).
#include "dlsd/net/torch_checkpoint.hpp"

#include <cmath>
#include <cstring>
#include <map>

#include "dlsd/error.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/weights_io.hpp"
#include "pickle.hpp"
#include "zip_reader.hpp"

namespace dlsd::net {

using detail::PyObj;
using detail::PyType;

namespace {

struct Archive {
  std::string prefix;
  std::map<std::string, std::span<const uint8_t>> entries;  // name without the prefix
};

Archive open_archive(std::span<const uint8_t> bytes, const std::string& src) {
  Archive a;
  const auto entries = detail::read_zip(bytes, src);
  bool found = false;
  for (const auto& e : entries)
    if (e.name == "data.pkl" || e.name.ends_with("/data.pkl")) {
      a.prefix = e.name.substr(0, e.name.size() - 8);  // keeps the trailing '/'
      found = true;
      break;
    }
  if (!found) fail(ErrorKind::Input, src + ": ZIP archive has no data.pkl: not a torch.save checkpoint");
  for (const auto& e : entries)
    if (e.name.starts_with(a.prefix)) a.entries[e.name.substr(a.prefix.size())] = e.data;
  if (auto it = a.entries.find("byteorder"); it != a.entries.end()) {
    const std::string bo(reinterpret_cast<const char*>(it->second.data()), it->second.size());
    if (bo != "little")
      fail(ErrorKind::Input,
           src + ": storages are stored '" + bo + "'-endian; only little-endian is supported");
  }
  if (!a.prefix.empty()) a.prefix.pop_back();  // drop the '/'
  return a;
}

// Bytes per element and a decoder for the storage classes a state_dict can hold.
struct StorageType {
  int esize = 0;
  float (*decode)(const uint8_t*) = nullptr;
};

float dec_f32(const uint8_t* p) {
  float v;
  std::memcpy(&v, p, 4);
  return v;
}
float dec_f16(const uint8_t* p) {
  uint16_t v;
  std::memcpy(&v, p, 2);
  return half_to_float(v);
}
float dec_f64(const uint8_t* p) {
  double v;
  std::memcpy(&v, p, 8);
  return float(v);
}

StorageType storage_type(const std::string& cls) {
  if (cls == "FloatStorage") return {4, dec_f32};
  if (cls == "HalfStorage") return {2, dec_f16};
  if (cls == "DoubleStorage") return {8, dec_f64};
  // Types a checkpoint may hold elsewhere (e.g. int64 num_batches_tracked): sizes only.
  if (cls == "LongStorage") return {8, nullptr};
  if (cls == "IntStorage") return {4, nullptr};
  if (cls == "ShortStorage" || cls == "BFloat16Storage") return {2, nullptr};
  if (cls == "ByteStorage" || cls == "CharStorage" || cls == "BoolStorage") return {1, nullptr};
  return {};
}

// torch.save(..., _use_new_zipfile_serialization=False) (torch < 1.6 default): a stream of pickles
// (magic number, protocol version 1001, sys_info, the object, the sorted storage keys), then per
// key an int64 element count and the raw little-endian data (torch/serialization.py _legacy_save).
constexpr uint8_t kLegacyMagic[] = {0x80, 0x02, 0x8a, 0x0a, 0x6c, 0xfc, 0x9c, 0x46,
                                    0xf9, 0x20, 0x6a, 0xa8, 0x50, 0x19, 0x2e};

bool is_legacy(std::span<const uint8_t> b) {
  return b.size() >= sizeof kLegacyMagic && std::memcmp(b.data(), kLegacyMagic, sizeof kLegacyMagic) == 0;
}

detail::Pickle open_legacy(std::span<const uint8_t> bytes, const std::string& src, Archive& a) {
  size_t pos = sizeof kLegacyMagic, n = 0;
  const auto next = [&] {
    detail::Pickle p = detail::unpickle(bytes.subspan(pos), src, &n);
    pos += n;
    return p;
  };
  {
    const detail::Pickle version = next();
    if (version.root().type != PyType::Int || version.root().i != 1001)
      fail(ErrorKind::Input, src + ": legacy torch file with an unsupported protocol version");
    const detail::Pickle sys = next();
    const PyObj* le = sys.root().get("little_endian");
    if (le && le->type == PyType::Bool && !le->b)
      fail(ErrorKind::Input, src + ": legacy torch file written on a big-endian machine: not supported");
  }
  detail::Pickle obj = next();
  const detail::Pickle keys = next();
  if (keys.root().type != PyType::List)
    fail(ErrorKind::Input, src + ": legacy torch file: no storage key list");
  std::map<std::string, int> esize;
  for (const PyObj* st : obj.storages()) esize[st->s] = storage_type(st->dtype).esize;
  for (const auto& k : keys.root().items) {
    if (k->type != PyType::Str)
      fail(ErrorKind::Input, src + ": legacy torch file: a storage key is not a string");
    const auto it = esize.find(k->s);
    if (it == esize.end() || it->second == 0)
      fail(ErrorKind::Input, src + ": legacy torch file: storage '" + k->s + "' has an unknown type");
    if (bytes.size() - pos < 8) fail(ErrorKind::Input, src + ": truncated (storage '" + k->s + "' header)");
    int64_t count;
    std::memcpy(&count, bytes.data() + pos, 8);
    pos += 8;
    if (count < 0 || uint64_t(count) > (bytes.size() - pos) / uint64_t(it->second))
      fail(ErrorKind::Input, src + ": truncated (storage '" + k->s + "' data)");
    const size_t nbytes = size_t(count) * size_t(it->second);
    a.entries["data/" + k->s] = bytes.subspan(pos, nbytes);
    pos += nbytes;
  }
  if (pos != bytes.size())
    fail(ErrorKind::Input,
         src + ": " + std::to_string(bytes.size() - pos) + " unexpected bytes after the storages");
  a.prefix = "(legacy torch format)";
  return obj;
}

Tensor to_tensor(const std::string& name, const PyObj& t, const Archive& a, const std::string& src) {
  const PyObj& st = *t.items.at(0);
  const StorageType ty = storage_type(st.dtype);
  if (!ty.decode)
    fail(ErrorKind::Input, src + ": tensor '" + name + "' has storage type " + st.dtype +
                               " (expected FloatStorage, HalfStorage or DoubleStorage)");
  auto it = a.entries.find("data/" + st.s);
  if (it == a.entries.end())
    fail(ErrorKind::Input, src + ": tensor '" + name + "' refers to missing storage data/" + st.s);
  const auto data = it->second;
  if (st.i < 0 || uint64_t(st.i) > data.size() / uint64_t(ty.esize))
    fail(ErrorKind::Input, src + ": storage data/" + st.s + " holds " + std::to_string(data.size()) +
                               " bytes, fewer than its " + std::to_string(st.i) + " elements");
  Tensor out{name, t.sizes, {}};
  // Highest element index reached through the strides must lie inside the storage.
  if (t.i < 0 || t.i > st.i)
    fail(ErrorKind::Input,
         src + ": tensor '" + name + "' has storage offset " + std::to_string(t.i) + " outside its storage");
  int64_t numel = 1, last = t.i;
  for (size_t d = 0; d < t.sizes.size(); ++d) {
    if (t.sizes[d] < 0 || t.sizes[d] > (int64_t(1) << 32) || t.strides[d] < 0 ||
        t.strides[d] > (int64_t(1) << 40))
      fail(ErrorKind::Input, src + ": tensor '" + name + "' has a bad size or stride");
    if (t.sizes[d] > 0 && numel > (int64_t(1) << 34) / t.sizes[d])
      fail(ErrorKind::Input, src + ": tensor '" + name + "' is absurdly large");
    numel *= t.sizes[d];
    // last += (size - 1) * stride, refusing anything that would pass the storage (or overflow).
    if (t.sizes[d] > 0 && t.strides[d] > 0) {
      if (t.sizes[d] - 1 > (st.i - last) / t.strides[d])
        fail(ErrorKind::Input, src + ": tensor '" + name + "' reaches past the end of its storage");
      last += (t.sizes[d] - 1) * t.strides[d];
    }
  }
  if (numel > 0 && last >= st.i)
    fail(ErrorKind::Input, src + ": tensor '" + name + "' reaches past the end of its storage");
  out.data.resize(size_t(numel));
  // Strided gather in row-major order (state_dict tensors are contiguous, but views need not be).
  std::vector<int64_t> idx(t.sizes.size(), 0);
  for (int64_t k = 0; k < numel; ++k) {
    int64_t off = t.i;
    for (size_t d = 0; d < idx.size(); ++d) off += idx[d] * t.strides[d];
    out.data[size_t(k)] = ty.decode(data.data() + size_t(off) * size_t(ty.esize));
    for (size_t d = idx.size(); d-- > 0;) {
      if (++idx[d] < t.sizes[d]) break;
      idx[d] = 0;
    }
  }
  return out;
}

// The dict that maps parameter names to tensors.
const PyObj& find_state_dict(const PyObj& root, const std::string& src, CheckpointInfo& info) {
  if (root.type != PyType::Dict)
    fail(ErrorKind::Input, src + ": the pickled checkpoint is a " + std::string(root.type_name()) +
                               ", expected a dict holding 'model'");
  for (const char* key : {"model", "state_dict"})
    if (const PyObj* m = root.get(key)) {
      for (const auto& [k, v] : root.dict)
        info.top_level_keys.push_back(k->type == PyType::Str ? k->s
                                                             : std::string("<") + k->type_name() + ">");
      if (m->type != PyType::Dict)
        fail(ErrorKind::Input,
             src + ": checkpoint['" + key + "'] is a " + m->type_name() + ", expected a state_dict");
      return *m;
    }
  bool tensors = !root.dict.empty();
  for (const auto& [k, v] : root.dict) tensors = tensors && v->type == PyType::Tensor;
  if (tensors) return root;  // a bare state_dict
  std::string keys;
  for (const auto& [k, v] : root.dict)
    if (k->type == PyType::Str) keys += (keys.empty() ? "" : ", ") + k->s;
  fail(ErrorKind::Input, src + ": checkpoint has no 'model' state_dict (top-level keys: " + keys + ")");
}

}  // namespace

Weights parse_torch_checkpoint(std::span<const uint8_t> bytes, const std::string& src,
                               CheckpointInfo* info_out) {
  CheckpointInfo info;
  Archive a;
  detail::Pickle pk;
  if (is_legacy(bytes)) {
    pk = open_legacy(bytes, src, a);
  } else {
    a = open_archive(bytes, src);
    pk = detail::unpickle(a.entries.at("data.pkl"), src);
  }
  info.archive_prefix = a.prefix;
  const PyObj& sd = find_state_dict(pk.root(), src, info);
  bool all_prefixed = !sd.dict.empty();
  for (const auto& [k, v] : sd.dict)
    all_prefixed = all_prefixed && k->type == PyType::Str && k->s.starts_with("module.");
  info.stripped_module_prefix = all_prefixed;
  std::vector<Tensor> tensors;
  for (const auto& [k, v] : sd.dict) {
    if (k->type != PyType::Str)
      fail(ErrorKind::Input,
           src + ": state_dict has a key of type " + std::string(k->type_name()) + ", expected str");
    const std::string name = all_prefixed ? k->s.substr(7) : k->s;
    if (v->type != PyType::Tensor)
      fail(ErrorKind::Input,
           src + ": state_dict entry '" + k->s + "' is a " + v->type_name() + ", expected a tensor");
    if (name.ends_with(".num_batches_tracked")) {
      ++info.skipped_num_batches_tracked;
      continue;
    }
    tensors.push_back(to_tensor(name, *v, a, src));
  }
  NetConfig cfg;
  try {
    cfg = detect_config(tensors);
  } catch (const Error& e) {
    fail(ErrorKind::Input, src + ": " + e.what());
  }
  // r: conf['model']['line_neighborhood'] when the checkpoint carries its training conf.
  if (const PyObj* conf = pk.root().get("conf"))
    if (const PyObj* model = conf->get("model"))
      if (const PyObj* r = model->get("line_neighborhood")) {
        const double v = r->type == PyType::Int ? double(r->i) : r->type == PyType::Float ? r->f : -1;
        if (!(v > 0 && v < 1000))
          fail(ErrorKind::Input, src + ": conf.model.line_neighborhood is not a positive number");
        cfg.r = float(v);
        info.r_from_conf = true;
      }
  Weights w = make_weights(cfg, std::move(tensors), src);
  if (info_out) *info_out = std::move(info);
  return w;
}

Weights load_torch_checkpoint(const std::string& path, CheckpointInfo* info) {
  const auto bytes = read_file_bytes(path);
  return parse_torch_checkpoint(bytes, path, info);
}

Weights load_any_weights(const std::string& path) {
  const auto bytes = read_file_bytes(path);
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), kWeightMagic, 8) == 0) return parse_weights(bytes, path);
  return parse_torch_checkpoint(bytes, path);
}

}  // namespace dlsd::net
