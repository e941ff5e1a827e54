// Opcode semantics: CPython Lib/pickletools.py (the documented opcode table). Only data is built;
// nothing is ever imported or executed.
#include "pickle.hpp"

#include <bit>
#include <cstdio>
#include <cstring>
#include <unordered_map>

#include "dlsd/error.hpp"

namespace dlsd::net::detail {

const char* PyObj::type_name() const {
  static constexpr const char* names[] = {"None",  "bool", "int",    "float",  "str",     "bytes", "list",
                                          "tuple", "dict", "global", "object", "storage", "tensor"};
  return names[int(type)];
}

const PyObj* PyObj::get(const std::string& key) const {
  if (type != PyType::Dict) return nullptr;
  for (const auto& [k, v] : dict)
    if (k->type == PyType::Str && k->s == key) return v.get();
  return nullptr;
}

Pickle::~Pickle() {
  for (auto& o : arena_) {
    o->items.clear();
    o->dict.clear();
    o->callable.reset();
  }
}

namespace {

class Unpickler {
 public:
  Unpickler(std::span<const uint8_t> b, const std::string& src, std::vector<Py>& arena)
      : b_(b), src_(src), arena_(arena) {}
  Py run();
  size_t pos() const { return pos_; }

 private:
  std::span<const uint8_t> b_;
  size_t pos_ = 0;
  size_t op_pos_ = 0;
  const std::string& src_;
  std::vector<Py>& arena_;
  std::vector<Py> stack_;
  std::vector<size_t> marks_;
  std::unordered_map<uint64_t, Py> memo_;

  [[noreturn]] void bad(const std::string& what) const {
    fail(ErrorKind::Input,
         src_ + ": data.pkl: " + what + " (opcode at offset " + std::to_string(op_pos_) + ")");
  }
  Py make(PyType t) {
    arena_.push_back(std::make_shared<PyObj>());
    arena_.back()->type = t;
    return arena_.back();
  }
  Py make_int(int64_t v) {
    Py p = make(PyType::Int);
    p->i = v;
    return p;
  }
  void need(size_t n) {
    if (b_.size() - pos_ < n) bad("truncated pickle");
  }
  template <class T>
  T le() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string raw(uint64_t n) {
    if (n > b_.size() - pos_) bad("truncated pickle (string of " + std::to_string(n) + " bytes)");
    std::string s(reinterpret_cast<const char*>(b_.data() + pos_), size_t(n));
    pos_ += size_t(n);
    return s;
  }
  std::string line() {
    size_t e = pos_;
    while (e < b_.size() && b_[e] != '\n') ++e;
    if (e == b_.size()) bad("truncated pickle (unterminated text argument)");
    std::string s(reinterpret_cast<const char*>(b_.data() + pos_), e - pos_);
    pos_ = e + 1;
    return s;
  }
  Py pop() {
    if (stack_.empty() || (!marks_.empty() && stack_.size() == marks_.back())) bad("stack underflow");
    Py p = std::move(stack_.back());
    stack_.pop_back();
    return p;
  }
  Py& top() {
    if (stack_.empty()) bad("stack underflow");
    return stack_.back();
  }
  std::vector<Py> pop_mark() {
    if (marks_.empty()) bad("no MARK on the stack");
    std::vector<Py> v(stack_.begin() + std::ptrdiff_t(marks_.back()), stack_.end());
    stack_.resize(marks_.back());
    marks_.pop_back();
    return v;
  }
  Py tuple(std::vector<Py> items) {
    Py t = make(PyType::Tuple);
    t->items = std::move(items);
    return t;
  }
  Py str(std::string s, PyType t = PyType::Str) {
    Py p = make(t);
    p->s = std::move(s);
    return p;
  }
  uint64_t text_index() {  // PUT / GET text argument
    const std::string s = line();
    if (s.empty() || s.size() > 18 || s.find_first_not_of("0123456789") != std::string::npos)
      bad("bad memo index '" + s + "'");
    return std::stoull(s);
  }
  Py memo_get(uint64_t k) {
    auto it = memo_.find(k);
    if (it == memo_.end()) bad("memo key " + std::to_string(k) + " undefined");
    return it->second;
  }
  void set_items(Py& target, std::vector<Py> kv) {
    if (kv.size() % 2) bad("SETITEMS with an odd number of items");
    if (target->type != PyType::Dict && target->type != PyType::Object)
      bad(std::string("SETITEM on a ") + target->type_name());
    for (size_t k = 0; k < kv.size(); k += 2) {
      bool replaced = false;
      if (kv[k]->type == PyType::Str)
        for (auto& [key, val] : target->dict)
          if (key->type == PyType::Str && key->s == kv[k]->s) val = kv[k + 1], replaced = true;
      if (!replaced) target->dict.emplace_back(kv[k], kv[k + 1]);
    }
  }
  void append(Py& target, std::vector<Py> v) {
    if (target->type != PyType::List && target->type != PyType::Object)
      bad(std::string("APPEND on a ") + target->type_name());
    for (auto& x : v) target->items.push_back(std::move(x));
  }
  Py persistent(const Py& pid);
  Py call(const Py& callable, const Py& args);
  Py rebuild_tensor(const Py& args);
};

uint64_t byteswap64(uint64_t v) {
  uint64_t r = 0;
  for (int k = 0; k < 8; ++k) r = (r << 8) | ((v >> (8 * k)) & 0xFF);
  return r;
}

std::vector<int64_t> int_tuple(const PyObj& t, bool& ok) {
  std::vector<int64_t> v;
  if (t.type != PyType::Tuple && t.type != PyType::List) ok = false;
  for (const auto& x : t.items) {
    if (x->type != PyType::Int) ok = false;
    v.push_back(x->i);
  }
  return v;
}

Py Unpickler::persistent(const Py& pid) {
  // torch.save: ('storage', <storage class global>, key str, location str, numel int); the legacy
  // format appends view_metadata (None).
  const auto& it = pid->items;
  if (pid->type != PyType::Tuple || it.size() < 5 || it.size() > 6 || it[0]->type != PyType::Str ||
      it[0]->s != "storage" || it[1]->type != PyType::Global || it[2]->type != PyType::Str ||
      it[4]->type != PyType::Int)
    bad("unsupported persistent id (expected torch's ('storage', type, key, location, numel))");
  Py s = make(PyType::Storage);
  s->dtype = it[1]->s.starts_with("torch.") ? it[1]->s.substr(6) : it[1]->s;
  s->s = it[2]->s;
  s->i = it[4]->i;
  return s;
}

Py Unpickler::rebuild_tensor(const Py& args) {
  // _rebuild_tensor_v2(storage, storage_offset, size, stride, requires_grad, backward_hooks[, metadata])
  const auto& a = args->items;
  bool ok = args->type == PyType::Tuple && a.size() >= 4 && a[0]->type == PyType::Storage &&
            a[1]->type == PyType::Int;
  Py t = make(PyType::Tensor);
  if (ok) {
    t->items = {a[0]};
    t->i = a[1]->i;
    t->sizes = int_tuple(*a[2], ok);
    t->strides = int_tuple(*a[3], ok);
  }
  if (!ok || t->sizes.size() != t->strides.size()) bad("malformed torch._utils._rebuild_tensor_v2 arguments");
  return t;
}

Py Unpickler::call(const Py& callable, const Py& args) {
  if (args->type != PyType::Tuple) bad("REDUCE arguments are not a tuple");
  if (callable->type == PyType::Global) {
    const std::string& n = callable->s;
    if (n == "collections.OrderedDict" || n == "builtins.dict" || n == "__builtin__.dict") {
      if (!args->items.empty()) bad(n + " called with arguments");
      return make(PyType::Dict);
    }
    if (n == "torch._utils._rebuild_tensor_v2" || n == "torch._utils._rebuild_tensor")
      return rebuild_tensor(args);
    if (n == "torch._utils._rebuild_parameter" || n == "torch._utils._rebuild_parameter_with_state") {
      if (args->items.empty() || args->items[0]->type != PyType::Tensor) bad("malformed " + n + " arguments");
      return args->items[0];
    }
  }
  Py o = make(PyType::Object);
  o->callable = callable;
  o->items = args->items;
  return o;
}

Py Unpickler::run() {
  while (true) {
    op_pos_ = pos_;
    need(1);
    const uint8_t op = b_[pos_++];
    switch (op) {
      case 0x80:
        (void)le<uint8_t>();
        break;  // PROTO
      case 0x95:
        (void)le<uint64_t>();
        break;     // FRAME
      case '.': {  // STOP
        Py r = pop();
        if (!stack_.empty() || !marks_.empty()) bad("STOP with a non-empty stack");
        return r;
      }
      case '(':
        marks_.push_back(stack_.size());
        break;
      case '0':
        (void)pop();
        break;
      case '1':
        (void)pop_mark();
        break;
      case '2':
        stack_.push_back(top());
        break;
      case 'N':
        stack_.push_back(make(PyType::None));
        break;
      case 0x88:
      case 0x89: {
        Py p = make(PyType::Bool);
        p->b = op == 0x88;
        stack_.push_back(p);
        break;
      }
      case 'J':
        stack_.push_back(make_int(le<int32_t>()));
        break;
      case 'K':
        stack_.push_back(make_int(le<uint8_t>()));
        break;
      case 'M':
        stack_.push_back(make_int(le<uint16_t>()));
        break;
      case 0x8a:
      case 0x8b: {  // LONG1 / LONG4: little-endian two's complement of n bytes
        const uint64_t n = op == 0x8a ? le<uint8_t>() : le<uint32_t>();
        if (n > 8) bad("integer of " + std::to_string(n) + " bytes does not fit 64 bits");
        const std::string s = raw(n);
        uint64_t v = 0;
        for (size_t k = 0; k < n; ++k) v |= uint64_t(uint8_t(s[k])) << (8 * k);
        if (n > 0 && n < 8 && (uint8_t(s[n - 1]) & 0x80)) v |= ~uint64_t(0) << (8 * n);
        stack_.push_back(make_int(int64_t(v)));
        break;
      }
      case 'I':
      case 'L': {  // INT / LONG (text); "01"/"00" are True/False
        std::string s = line();
        if (!s.empty() && s.back() == 'L') s.pop_back();
        if (op == 'I' && (s == "01" || s == "00")) {
          Py p = make(PyType::Bool);
          p->b = s == "01";
          stack_.push_back(p);
          break;
        }
        try {
          stack_.push_back(make_int(std::stoll(s)));
        } catch (const std::exception&) {
          bad("bad integer literal '" + s + "'");
        }
        break;
      }
      case 'G': {  // BINFLOAT: big-endian double
        const uint64_t v = le<uint64_t>();
        Py p = make(PyType::Float);
        p->f = std::bit_cast<double>(byteswap64(v));
        stack_.push_back(p);
        break;
      }
      case 'F': {
        const std::string s = line();
        Py p = make(PyType::Float);
        try {
          p->f = std::stod(s);
        } catch (const std::exception&) {
          bad("bad float literal '" + s + "'");
        }
        stack_.push_back(p);
        break;
      }
      case 'X':
        stack_.push_back(str(raw(le<uint32_t>())));
        break;  // BINUNICODE
      case 0x8c:
        stack_.push_back(str(raw(le<uint8_t>())));
        break;  // SHORT_BINUNICODE
      case 0x8d:
        stack_.push_back(str(raw(le<uint64_t>())));
        break;  // BINUNICODE8
      case 'V':
        stack_.push_back(str(line()));
        break;  // UNICODE (raw)
      case 'T':
        stack_.push_back(str(raw(le<uint32_t>()), PyType::Bytes));
        break;  // BINSTRING
      case 'U':
        stack_.push_back(str(raw(le<uint8_t>()), PyType::Bytes));
        break;  // SHORT_BINSTRING
      case 'B':
        stack_.push_back(str(raw(le<uint32_t>()), PyType::Bytes));
        break;  // BINBYTES
      case 'C':
        stack_.push_back(str(raw(le<uint8_t>()), PyType::Bytes));
        break;  // SHORT_BINBYTES
      case ']':
        stack_.push_back(make(PyType::List));
        break;
      case ')':
        stack_.push_back(tuple({}));
        break;
      case '}':
        stack_.push_back(make(PyType::Dict));
        break;
      case 'l': {
        Py l = make(PyType::List);
        l->items = pop_mark();
        stack_.push_back(l);
        break;
      }
      case 't':
        stack_.push_back(tuple(pop_mark()));
        break;
      case 0x85:
      case 0x86:
      case 0x87: {  // TUPLE1..3
        std::vector<Py> v(size_t(op - 0x84));
        for (size_t k = v.size(); k-- > 0;) v[k] = pop();
        stack_.push_back(tuple(std::move(v)));
        break;
      }
      case 'd': {
        Py d = make(PyType::Dict);
        set_items(d, pop_mark());
        stack_.push_back(d);
        break;
      }
      case 'a': {
        Py v = pop();
        append(top(), {v});
        break;
      }
      case 'e': {
        auto v = pop_mark();
        append(top(), std::move(v));
        break;
      }
      case 's': {
        Py v = pop(), k = pop();
        set_items(top(), {k, v});
        break;
      }
      case 'u': {
        auto kv = pop_mark();
        set_items(top(), std::move(kv));
        break;
      }
      case 'c': {  // GLOBAL module\nname\n
        std::string m = line();
        stack_.push_back(str(m + "." + line(), PyType::Global));
        break;
      }
      case 0x93: {  // STACK_GLOBAL
        Py name = pop(), mod = pop();
        if (mod->type != PyType::Str || name->type != PyType::Str) bad("STACK_GLOBAL needs two strings");
        stack_.push_back(str(mod->s + "." + name->s, PyType::Global));
        break;
      }
      case 'R': {
        Py args = pop(), fn = pop();
        stack_.push_back(call(fn, args));
        break;
      }
      case 0x81: {  // NEWOBJ cls args
        Py args = pop(), cls = pop();
        stack_.push_back(call(cls, args));
        break;
      }
      case 'b': {  // BUILD: the state (e.g. an OrderedDict's _metadata) is not needed
        (void)pop();
        (void)top();
        break;
      }
      case 'Q': {
        Py pid = pop();
        stack_.push_back(persistent(pid));
        break;
      }
      case 'p':
        memo_[text_index()] = top();
        break;  // PUT (text)
      case 'q':
        memo_[le<uint8_t>()] = top();
        break;
      case 'r':
        memo_[le<uint32_t>()] = top();
        break;
      case 0x94:
        memo_[memo_.size()] = top();
        break;  // MEMOIZE
      case 'g':
        stack_.push_back(memo_get(text_index()));
        break;
      case 'h':
        stack_.push_back(memo_get(le<uint8_t>()));
        break;
      case 'j':
        stack_.push_back(memo_get(le<uint32_t>()));
        break;
      default: {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02x", op);
        bad(std::string("unsupported pickle opcode ") + hex);
      }
    }
  }
}

}  // namespace

Pickle unpickle(std::span<const uint8_t> bytes, const std::string& source, size_t* consumed) {
  Pickle p;
  Unpickler u(bytes, source, p.arena_);
  p.root_ = u.run();
  if (consumed) {
    *consumed = u.pos();
  } else if (u.pos() != bytes.size()) {
    fail(ErrorKind::Input, source + ": data.pkl: " + std::to_string(bytes.size() - u.pos()) +
                               " unexpected bytes after the STOP opcode");
  }
  return p;
}

std::vector<const PyObj*> Pickle::storages() const {
  std::vector<const PyObj*> out;
  for (const auto& o : arena_)
    if (o->type == PyType::Storage) out.push_back(o.get());
  return out;
}

}  // namespace dlsd::net::detail
