// SPDX-License-Identifier: MIT
// Internal: .npy reader with a minimal pickle interpreter for np.save'd dicts of arrays.
#include "libness/src/pose/npy_reader.hpp"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>

#include "ness/error.hpp"

namespace ness::pose_internal {
namespace {

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open '" + path + "'");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Converts raw little/big-endian bytes of a dtype ('<f8', '|u1', ...) to doubles.
std::vector<double> Convert(const std::string& raw,
                            const std::string& descr,
                            size_t count,
                            const std::string& what) {
  if (descr.size() < 3) throw IoError(what + ": unsupported dtype '" + descr + "'");
  const char order = descr[0], kind = descr[1];
  const int size = std::stoi(descr.substr(2));
  if (order == '>') throw IoError(what + ": big-endian dtype '" + descr + "' is not supported");
  if (raw.size() < count * static_cast<size_t>(size)) {
    throw IoError(what + ": array data is truncated");
  }
  std::vector<double> out(count);
  for (size_t i = 0; i < count; ++i) {
    const char* p = raw.data() + i * size;
    if (kind == 'f' && size == 8) {
      double v;
      std::memcpy(&v, p, 8);
      out[i] = v;
    } else if (kind == 'f' && size == 4) {
      float v;
      std::memcpy(&v, p, 4);
      out[i] = v;
    } else if (kind == 'i' && size == 4) {
      int32_t v;
      std::memcpy(&v, p, 4);
      out[i] = v;
    } else if (kind == 'i' && size == 8) {
      int64_t v;
      std::memcpy(&v, p, 8);
      out[i] = static_cast<double>(v);
    } else if (kind == 'u' && size == 1) {
      out[i] = static_cast<unsigned char>(*p);
    } else {
      throw IoError(what + ": unsupported dtype '" + descr + "'");
    }
  }
  return out;
}

// ---- pickle values ----
struct Obj;
using Ref = std::shared_ptr<Obj>;
struct Obj {
  enum Kind {
    kNone,
    kBool,
    kInt,
    kFloat,
    kStr,
    kBytes,
    kTuple,
    kList,
    kDict,
    kGlobal,
    kObject,
    kMark
  };
  Kind kind = kNone;
  long long i = 0;
  double f = 0;
  std::string s;                          // str, bytes, global name ("module.name")
  std::vector<Ref> items;                 // tuple / list
  std::vector<std::pair<Ref, Ref>> dict;  // dict
  Ref callable, args, state;              // object built by REDUCE / BUILD
};

Ref Make(Obj::Kind k) {
  auto o = std::make_shared<Obj>();
  o->kind = k;
  return o;
}

class Unpickler {
 public:
  Unpickler(const std::string& bytes, std::string what) : b_(bytes), what_(std::move(what)) {}

  Ref Run() {
    while (true) {
      const unsigned char op = U8();
      switch (op) {
        case 0x80:
          U8();
          break;  // PROTO
        case 0x95:
          Bytes(8);
          break;  // FRAME
        case 0x94:
          memo_[memo_.size()] = Top();
          break;  // MEMOIZE
        case 'q':
          memo_[U8()] = Top();
          break;  // BINPUT
        case 'r':
          memo_[U32()] = Top();
          break;  // LONG_BINPUT
        case 'h':
          Push(Memo(U8()));
          break;  // BINGET
        case 'j':
          Push(Memo(U32()));
          break;  // LONG_BINGET
        case 0x8c:
          PushStr(Obj::kStr, U8());
          break;  // SHORT_BINUNICODE
        case 'X':
          PushStr(Obj::kStr, U32());
          break;  // BINUNICODE
        case 'U':
          PushStr(Obj::kStr, U8());
          break;  // SHORT_BINSTRING
        case 'T':
          PushStr(Obj::kStr, U32());
          break;  // BINSTRING
        case 'C':
          PushStr(Obj::kBytes, U8());
          break;  // SHORT_BINBYTES
        case 'B':
          PushStr(Obj::kBytes, U32());
          break;  // BINBYTES
        case 'K':
          PushInt(U8());
          break;
        case 'M':
          PushInt(U8() | (U8() << 8));
          break;
        case 'J':
          PushInt(static_cast<int32_t>(U32()));
          break;
        case 'G': {  // BINFLOAT, big-endian double
          uint64_t v = 0;
          for (int k = 0; k < 8; ++k) v = (v << 8) | U8();
          auto o = Make(Obj::kFloat);
          std::memcpy(&o->f, &v, 8);
          Push(o);
          break;
        }
        case 'N':
          Push(Make(Obj::kNone));
          break;
        case 0x88:
        case 0x89: {
          auto o = Make(Obj::kBool);
          o->i = op == 0x88;
          Push(o);
          break;
        }
        case '(':
          Push(Make(Obj::kMark));
          break;
        case ')':
          Push(Make(Obj::kTuple));
          break;
        case 0x85:
        case 0x86:
        case 0x87: {
          auto t = Make(Obj::kTuple);
          const int n = op - 0x84;
          t->items.assign(stack_.end() - n, stack_.end());
          stack_.resize(stack_.size() - n);
          Push(t);
          break;
        }
        case 't':
        case 'l': {
          auto t = Make(op == 't' ? Obj::kTuple : Obj::kList);
          t->items = PopToMark();
          Push(t);
          break;
        }
        case ']':
          Push(Make(Obj::kList));
          break;
        case '}':
          Push(Make(Obj::kDict));
          break;
        case 'd': {
          auto d = Make(Obj::kDict);
          auto items = PopToMark();
          for (size_t k = 0; k + 1 < items.size(); k += 2)
            d->dict.emplace_back(items[k], items[k + 1]);
          Push(d);
          break;
        }
        case 'a': {
          Ref v = Pop();
          Top()->items.push_back(v);
          break;
        }
        case 'e': {
          auto items = PopToMark();
          for (auto& v : items) Top()->items.push_back(v);
          break;
        }
        case 's': {
          Ref v = Pop(), k = Pop();
          Top()->dict.emplace_back(k, v);
          break;
        }
        case 'u': {
          auto items = PopToMark();
          for (size_t k = 0; k + 1 < items.size(); k += 2)
            Top()->dict.emplace_back(items[k], items[k + 1]);
          break;
        }
        case 0x93: {  // STACK_GLOBAL
          Ref name = Pop(), module = Pop();
          auto g = Make(Obj::kGlobal);
          g->s = module->s + "." + name->s;
          Push(g);
          break;
        }
        case 'c': {  // GLOBAL
          auto g = Make(Obj::kGlobal);
          const std::string module = Line();  // two statements: operand order is unspecified
          g->s = module + "." + Line();
          Push(g);
          break;
        }
        case 'R': {
          Ref args = Pop(), callable = Pop();
          auto o = Make(Obj::kObject);
          o->callable = callable;
          o->args = args;
          Push(o);
          break;
        }
        case 'b': {
          Ref state = Pop();
          Top()->state = state;
          break;
        }
        case '.':
          return Pop();
        default: {
          std::ostringstream s;
          s << what_ << ": unsupported pickle opcode 0x" << std::hex << static_cast<int>(op)
            << " at byte " << std::dec << (pos_ - 1);
          throw IoError(s.str());
        }
      }
    }
  }

 private:
  unsigned U8() {
    if (pos_ >= b_.size()) throw IoError(what_ + ": pickle is truncated");
    return static_cast<unsigned char>(b_[pos_++]);
  }
  uint32_t U32() {
    uint32_t v = 0;
    for (int k = 0; k < 4; ++k) v |= static_cast<uint32_t>(U8()) << (8 * k);
    return v;
  }
  std::string Bytes(size_t n) {
    if (pos_ + n > b_.size()) throw IoError(what_ + ": pickle is truncated");
    std::string s = b_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  std::string Line() {
    const size_t end = b_.find('\n', pos_);
    if (end == std::string::npos) throw IoError(what_ + ": pickle is truncated");
    std::string s = b_.substr(pos_, end - pos_);
    pos_ = end + 1;
    return s;
  }
  void Push(Ref r) { stack_.push_back(std::move(r)); }
  void PushStr(Obj::Kind k, size_t n) {
    auto o = Make(k);
    o->s = Bytes(n);
    Push(o);
  }
  void PushInt(long long v) {
    auto o = Make(Obj::kInt);
    o->i = v;
    Push(o);
  }
  Ref Top() {
    if (stack_.empty()) throw IoError(what_ + ": malformed pickle (stack underflow)");
    return stack_.back();
  }
  Ref Pop() {
    Ref r = Top();
    stack_.pop_back();
    return r;
  }
  Ref Memo(size_t k) {
    auto it = memo_.find(k);
    if (it == memo_.end()) throw IoError(what_ + ": malformed pickle (bad memo reference)");
    return it->second;
  }
  std::vector<Ref> PopToMark() {
    size_t k = stack_.size();
    while (k > 0 && stack_[k - 1]->kind != Obj::kMark) --k;
    if (k == 0) throw IoError(what_ + ": malformed pickle (no mark)");
    std::vector<Ref> items(stack_.begin() + k, stack_.end());
    stack_.resize(k - 1);
    return items;
  }

  const std::string& b_;
  std::string what_;
  size_t pos_ = 0;
  std::vector<Ref> stack_;
  std::map<size_t, Ref> memo_;
};

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

bool IsNdarray(const Ref& o) {
  return o && o->kind == Obj::kObject && o->callable && o->callable->kind == Obj::kGlobal &&
         EndsWith(o->callable->s, "._reconstruct") && o->state && o->state->kind == Obj::kTuple &&
         o->state->items.size() >= 5;
}

// Protocol-2 pickles from Python 3 store bytes as _codecs.encode(str, 'latin1'): undo it
// (the str is UTF-8 in the pickle; every code point is < 256).
bool LatinBytes(const Ref& o, std::string* out) {
  if (o->kind == Obj::kBytes) {
    *out = o->s;
    return true;
  }
  if (o->kind != Obj::kObject || !o->callable || o->callable->s != "_codecs.encode" || !o->args ||
      o->args->items.empty() || o->args->items[0]->kind != Obj::kStr) {
    return false;
  }
  const std::string& u = o->args->items[0]->s;
  out->clear();
  for (size_t i = 0; i < u.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(u[i]);
    if (c < 0x80) {
      out->push_back(static_cast<char>(c));
    } else if ((c & 0xe0) == 0xc0 && i + 1 < u.size()) {
      out->push_back(
          static_cast<char>(((c & 0x1f) << 6) | (static_cast<unsigned char>(u[++i]) & 0x3f)));
    } else {
      return false;
    }
  }
  return true;
}

// A numeric ndarray object -> NpyArray; returns false for object arrays.
bool ToArray(const Ref& o, const std::string& what, NpyArray* out) {
  const auto& st = o->state->items;
  const Ref& shape = st[1];
  const Ref& dtype = st[2];
  std::string raw;
  if (!LatinBytes(st[4], &raw)) return false;
  if (!dtype || dtype->kind != Obj::kObject || !dtype->args || dtype->args->items.empty()) {
    throw IoError(what + ": ndarray without a dtype");
  }
  std::string code = dtype->args->items[0]->s;  // "f8"
  std::string order = "<";
  if (dtype->state && dtype->state->kind == Obj::kTuple && dtype->state->items.size() > 1 &&
      dtype->state->items[1]->kind == Obj::kStr) {
    order = dtype->state->items[1]->s;
  }
  if (order == "|" || order == "=") order = "<";
  if (st[3]->kind == Obj::kBool && st[3]->i)
    throw IoError(what + ": Fortran-order arrays are not supported");
  size_t count = 1;
  out->shape.clear();
  for (const Ref& d : shape->items) {
    out->shape.push_back(static_cast<int>(d->i));
    count *= static_cast<size_t>(d->i);
  }
  out->data = Convert(raw, order + code, count, what);
  return true;
}

// Finds the first dict inside the pickled object (the 0-d object array's element).
Ref FindDict(const Ref& o, int depth = 0) {
  if (!o || depth > 8) return nullptr;
  if (o->kind == Obj::kDict) return o;
  for (const Ref& r : o->items) {
    if (Ref d = FindDict(r, depth + 1)) return d;
  }
  if (o->state) return FindDict(o->state, depth + 1);
  return nullptr;
}

struct NpyHeader {
  std::string descr;
  bool fortran = false;
  std::vector<int> shape;
  size_t data_offset = 0;
};

NpyHeader ParseHeader(const std::string& b, const std::string& path) {
  if (b.size() < 10 || b.compare(0, 6, "\x93NUMPY") != 0)
    throw IoError("'" + path + "' is not a .npy file");
  const int major = static_cast<unsigned char>(b[6]);
  size_t len = 0, start = 0;
  if (major == 1) {
    len = static_cast<unsigned char>(b[8]) | (static_cast<unsigned char>(b[9]) << 8);
    start = 10;
  } else {
    if (b.size() < 12) throw IoError("'" + path + "': truncated .npy header");
    for (int k = 0; k < 4; ++k)
      len |= static_cast<size_t>(static_cast<unsigned char>(b[8 + k])) << (8 * k);
    start = 12;
  }
  if (start + len > b.size()) throw IoError("'" + path + "': truncated .npy header");
  const std::string h = b.substr(start, len);
  NpyHeader out;
  out.data_offset = start + len;
  auto value_after = [&](const std::string& key) {
    const size_t k = h.find("'" + key + "'");
    if (k == std::string::npos) throw IoError("'" + path + "': .npy header lacks '" + key + "'");
    return h.find(':', k) + 1;
  };
  size_t p = h.find('\'', value_after("descr"));
  out.descr = h.substr(p + 1, h.find('\'', p + 1) - p - 1);
  p = value_after("fortran_order");
  out.fortran = h.compare(h.find_first_not_of(' ', p), 4, "True") == 0;
  p = h.find('(', value_after("shape"));
  const std::string dims = h.substr(p + 1, h.find(')', p) - p - 1);
  std::stringstream ds(dims);
  std::string tok;
  while (std::getline(ds, tok, ',')) {
    if (tok.find_first_not_of(' ') == std::string::npos) continue;
    out.shape.push_back(std::stoi(tok));
  }
  return out;
}

}  // namespace

NpyArray ReadNpyArray(const std::string& path) {
  const std::string b = ReadAll(path);
  const NpyHeader h = ParseHeader(b, path);
  if (h.descr.find('O') != std::string::npos) {
    throw IoError("'" + path + "' holds pickled objects, not a numeric array");
  }
  if (h.fortran) throw IoError("'" + path + "': Fortran-order arrays are not supported");
  NpyArray a;
  a.shape = h.shape;
  size_t count = 1;
  for (int d : h.shape) count *= static_cast<size_t>(d);
  std::string descr = h.descr;
  if (descr[0] == '|' || descr[0] == '=') descr[0] = '<';
  a.data = Convert(b.substr(h.data_offset), descr, count, "'" + path + "'");
  return a;
}

std::map<std::string, NpyArray> ParsePickledArrayDict(const std::string& bytes,
                                                      const std::string& what) {
  Unpickler u(bytes, what);
  const Ref root = u.Run();
  const Ref dict = FindDict(root);
  if (!dict) throw IoError(what + ": the pickle holds no dict");
  std::map<std::string, NpyArray> out;
  for (const auto& [key, value] : dict->dict) {
    if (key->kind != Obj::kStr || !IsNdarray(value)) continue;
    NpyArray a;
    if (ToArray(value, what, &a)) out[key->s] = std::move(a);
  }
  return out;
}

std::map<std::string, NpyArray> ReadNpyPickledDict(const std::string& path) {
  const std::string b = ReadAll(path);
  const NpyHeader h = ParseHeader(b, path);
  if (h.descr.find('O') == std::string::npos) {
    throw IoError("'" + path + "' holds a numeric array, not a pickled dict");
  }
  return ParsePickledArrayDict(b.substr(h.data_offset), "'" + path + "'");
}

}  // namespace ness::pose_internal
