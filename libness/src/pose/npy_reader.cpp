// SPDX-License-Identifier: MIT
// Internal: .npy reader with a minimal pickle interpreter for np.save'd dicts of arrays.
#include "libness/src/pose/npy_reader.hpp"

#include <zlib.h>

#include <climits>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <memory>
#include <set>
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

// UTF-32LE code points -> UTF-8 (NumPy '<U' strings; trailing NULs are padding).
std::string Utf8FromUtf32(const char* p, size_t chars) {
  std::string out;
  for (size_t i = 0; i < chars; ++i) {
    uint32_t c;
    std::memcpy(&c, p + 4 * i, 4);
    if (c == 0) break;
    if (c < 0x80) {
      out += static_cast<char>(c);
    } else if (c < 0x800) {
      out += static_cast<char>(0xc0 | (c >> 6));
      out += static_cast<char>(0x80 | (c & 0x3f));
    } else if (c < 0x10000) {
      out += static_cast<char>(0xe0 | (c >> 12));
      out += static_cast<char>(0x80 | ((c >> 6) & 0x3f));
      out += static_cast<char>(0x80 | (c & 0x3f));
    } else {
      out += static_cast<char>(0xf0 | (c >> 18));
      out += static_cast<char>(0x80 | ((c >> 12) & 0x3f));
      out += static_cast<char>(0x80 | ((c >> 6) & 0x3f));
      out += static_cast<char>(0x80 | (c & 0x3f));
    }
  }
  return out;
}

template <typename T>
double Load(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return static_cast<double>(v);
}

// Decodes `count` elements of dtype `descr` ('<f8', '|u1', '<U12', '|S5', '|b1', ...) from raw
// little-endian bytes into out->data (numbers) or out->strings (string dtypes).
void Decode(const std::string& raw,
            const std::string& descr,
            size_t count,
            const std::string& what,
            NpyArray* out) {
  if (descr.size() < 3) throw IoError(what + ": unsupported dtype '" + descr + "'");
  const char order = descr[0], kind = descr[1];
  const std::string digits = descr.substr(2);
  // At most 6 digits: no supported item is larger (and std::stoul cannot overflow).
  if (digits.size() > 6 || digits.find_first_not_of("0123456789") != std::string::npos) {
    throw IoError(what + ": unsupported dtype '" + descr + "'");
  }
  const size_t n = std::stoul(digits);
  if (order == '>' && n > 1) {
    throw IoError(what + ": big-endian dtype '" + descr + "' is not supported");
  }
  const size_t size = kind == 'U' ? 4 * n : n;
  if (size == 0 || raw.size() / size < count) throw IoError(what + ": array data is truncated");
  out->data.clear();
  out->strings.clear();
  if (kind == 'U' || kind == 'S') {
    for (size_t i = 0; i < count; ++i) {
      const char* p = raw.data() + i * size;
      if (kind == 'U') {
        out->strings.push_back(Utf8FromUtf32(p, n));
      } else {
        out->strings.emplace_back(p, strnlen(p, n));
      }
    }
    return;
  }
  out->data.resize(count);
  for (size_t i = 0; i < count; ++i) {
    const char* p = raw.data() + i * size;
    double v;
    if (kind == 'f' && n == 8) {
      v = Load<double>(p);
    } else if (kind == 'f' && n == 4) {
      v = Load<float>(p);
    } else if (kind == 'i' && n == 1) {
      v = Load<int8_t>(p);
    } else if (kind == 'i' && n == 2) {
      v = Load<int16_t>(p);
    } else if (kind == 'i' && n == 4) {
      v = Load<int32_t>(p);
    } else if (kind == 'i' && n == 8) {
      v = Load<int64_t>(p);
    } else if ((kind == 'u' || kind == 'b') && n == 1) {
      v = Load<uint8_t>(p);
    } else if (kind == 'u' && n == 2) {
      v = Load<uint16_t>(p);
    } else if (kind == 'u' && n == 4) {
      v = Load<uint32_t>(p);
    } else if (kind == 'u' && n == 8) {
      v = Load<uint64_t>(p);
    } else {
      throw IoError(what + ": unsupported dtype '" + descr + "'");
    }
    out->data[i] = v;
  }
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

Ref MakeObj(Obj::Kind k) {
  auto o = std::make_shared<Obj>();
  o->kind = k;
  return o;
}

// A pickle dimension or count: an integer in [0, INT_MAX].
int Dimension(const Ref& d, const std::string& what) {
  if (!d || d->kind != Obj::kInt || d->i < 0 || d->i > INT_MAX) {
    throw IoError(what + ": an array dimension is not an integer in [0, 2^31)");
  }
  return static_cast<int>(d->i);
}

// The product of `shape`, refused when it exceeds `limit` (the elements the data can hold).
size_t ElementCount(const std::vector<int>& shape, size_t limit, const std::string& what) {
  size_t count = 1;
  for (int d : shape) {
    if (d < 0) throw IoError(what + ": negative array dimension");
    if (d == 0) return 0;
    if (count > limit / static_cast<size_t>(d)) {
      throw IoError(what + ": the array's shape holds more elements than its data");
    }
    count *= static_cast<size_t>(d);
  }
  return count;
}

class Unpickler {
 public:
  Unpickler(const std::string& bytes, std::string what) : b_(bytes), what_(std::move(what)) {}
  Unpickler(const Unpickler&) = delete;
  Unpickler& operator=(const Unpickler&) = delete;
  // A pickle can make objects refer to themselves (APPEND a list to itself through the memo):
  // the links are cut here, so no reference cycle outlives the parse.
  ~Unpickler() {
    for (const Ref& o : all_) {
      o->items.clear();
      o->dict.clear();
      o->callable.reset();
      o->args.reset();
      o->state.reset();
    }
  }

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
        case 0x8a: {  // LONG1: little-endian two's complement of n bytes
          const unsigned n = U8();
          if (n > 8) throw IoError(what_ + ": pickle integer wider than 64 bits");
          uint64_t v = 0;
          for (unsigned k = 0; k < n; ++k) v |= static_cast<uint64_t>(U8()) << (8 * k);
          if (n > 0 && n < 8 && (v >> (8 * n - 1)) & 1) v |= ~uint64_t{0} << (8 * n);
          PushInt(static_cast<long long>(v));
          break;
        }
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
          const size_t n = op - 0x84u;
          if (stack_.size() < n) throw IoError(what_ + ": malformed pickle (stack underflow)");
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
  Ref Make(Obj::Kind k) {
    Ref o = MakeObj(k);
    all_.push_back(o);
    return o;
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
  std::vector<Ref> all_;  // every object made, for the destructor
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
  if (dtype->args->items[0]->kind != Obj::kStr) throw IoError(what + ": ndarray without a dtype");
  std::string code = dtype->args->items[0]->s;  // "f8"
  std::string order = "<";
  if (dtype->state && dtype->state->kind == Obj::kTuple && dtype->state->items.size() > 1 &&
      dtype->state->items[1]->kind == Obj::kStr) {
    order = dtype->state->items[1]->s;
  }
  if (order == "|" || order == "=") order = "<";
  if (st[3]->kind == Obj::kBool && st[3]->i)
    throw IoError(what + ": Fortran-order arrays are not supported");
  out->shape.clear();
  for (const Ref& d : shape->items) out->shape.push_back(Dimension(d, what));
  const size_t count = ElementCount(out->shape, raw.size(), what);
  Decode(raw, order + code, count, what, out);
  return true;
}

// Finds the first dict inside the pickled object (the 0-d object array's element). Objects
// shared through the memo are visited once (a pickle of n bytes can nest n^8 paths).
Ref FindDict(const Ref& o, std::set<const Obj*>* seen, int depth = 0) {
  if (!o || depth > 8 || !seen->insert(o.get()).second) return nullptr;
  if (o->kind == Obj::kDict) return o;
  for (const Ref& r : o->items) {
    if (Ref d = FindDict(r, seen, depth + 1)) return d;
  }
  if (o->state) return FindDict(o->state, seen, depth + 1);
  return nullptr;
}

Ref FindDict(const Ref& o) {
  std::set<const Obj*> seen;
  return FindDict(o, &seen);
}

struct NpyHeader {
  std::string descr;
  bool fortran = false;
  std::vector<int> shape;
  size_t data_offset = 0;
};

NpyHeader ParseHeader(const std::string& b, const std::string& what) {
  if (b.size() < 10 || b.compare(0, 6, "\x93NUMPY") != 0)
    throw IoError(what + " is not a .npy file");
  const int major = static_cast<unsigned char>(b[6]);
  size_t len = 0, start = 0;
  if (major == 1) {
    len = static_cast<unsigned char>(b[8]) | (static_cast<unsigned char>(b[9]) << 8);
    start = 10;
  } else {
    if (b.size() < 12) throw IoError(what + ": truncated .npy header");
    for (int k = 0; k < 4; ++k)
      len |= static_cast<size_t>(static_cast<unsigned char>(b[8 + k])) << (8 * k);
    start = 12;
  }
  if (start + len > b.size()) throw IoError(what + ": truncated .npy header");
  const std::string h = b.substr(start, len);
  NpyHeader out;
  out.data_offset = start + len;
  // The header is a Python dict literal, e.g. {'descr': '<f8', 'fortran_order': False,
  // 'shape': (3, 4), }: each value must have the form NumPy writes.
  auto value_at = [&](const std::string& key) {
    const size_t k = h.find("'" + key + "'");
    if (k == std::string::npos) throw IoError(what + ": .npy header lacks '" + key + "'");
    size_t p = h.find_first_not_of(' ', k + key.size() + 2);
    if (p == std::string::npos || h[p] != ':') {
      throw IoError(what + ": malformed .npy header (no ':' after '" + key + "')");
    }
    p = h.find_first_not_of(' ', p + 1);
    if (p == std::string::npos) throw IoError(what + ": malformed .npy header ('" + key + "')");
    return p;
  };
  size_t p = value_at("descr");
  const size_t close = h[p] == '\'' ? h.find('\'', p + 1) : std::string::npos;
  if (close == std::string::npos) throw IoError(what + ": unsupported .npy dtype (not a string)");
  out.descr = h.substr(p + 1, close - p - 1);
  p = value_at("fortran_order");
  if (h.compare(p, 4, "True") == 0) {
    out.fortran = true;
  } else if (h.compare(p, 5, "False") != 0) {
    throw IoError(what + ": malformed .npy header ('fortran_order' is not True or False)");
  }
  p = value_at("shape");
  const size_t end = h[p] == '(' ? h.find(')', p) : std::string::npos;
  if (end == std::string::npos) throw IoError(what + ": malformed .npy header ('shape')");
  const std::string dims = h.substr(p + 1, end - p - 1);
  std::stringstream ds(dims);
  std::string tok;
  while (std::getline(ds, tok, ',')) {
    const size_t first = tok.find_first_not_of(' ');
    if (first == std::string::npos) continue;
    const size_t last = tok.find_last_not_of(' ');
    const std::string digits = tok.substr(first, last - first + 1);
    if (digits.empty() || digits.size() > 10 ||
        digits.find_first_not_of("0123456789") != std::string::npos ||
        std::stoll(digits) > INT_MAX) {
      throw IoError(what + ": .npy shape entry '" + digits + "' is not an integer in [0, 2^31)");
    }
    out.shape.push_back(std::stoi(digits));
  }
  return out;
}

// A NumPy scalar pickle: numpy.core.multiarray.scalar(dtype, bytes).
bool ScalarValue(const Ref& o, const std::string& what, double* out) {
  if (!o || o->kind != Obj::kObject || !o->callable || !EndsWith(o->callable->s, ".scalar") ||
      !o->args || o->args->items.size() < 2) {
    return false;
  }
  const Ref& dtype = o->args->items[0];
  if (!dtype || dtype->kind != Obj::kObject || !dtype->args || dtype->args->items.empty())
    return false;
  std::string raw;
  if (!LatinBytes(o->args->items[1], &raw)) return false;
  NpyArray a;
  Decode(raw, "<" + dtype->args->items[0]->s, 1, what, &a);
  if (a.data.size() != 1) return false;
  *out = a.data[0];
  return true;
}

NpyValue ToValue(const Ref& o, const std::string& what) {
  NpyValue v;
  if (!o || o->kind == Obj::kNone) return v;
  double x = 0;
  if (o->kind == Obj::kInt || o->kind == Obj::kBool) {
    v.kind = NpyValue::kNumber;
    v.number = static_cast<double>(o->i);
  } else if (o->kind == Obj::kFloat) {
    v.kind = NpyValue::kNumber;
    v.number = o->f;
  } else if (o->kind == Obj::kStr) {
    v.kind = NpyValue::kString;
    v.text = o->s;
  } else if (IsNdarray(o) && ToArray(o, what, &v.array)) {
    v.kind = NpyValue::kArray;
  } else if (ScalarValue(o, what, &x)) {
    v.kind = NpyValue::kNumber;
    v.number = x;
  } else {
    v.kind = NpyValue::kOther;
  }
  return v;
}

// Numbers of a list / tuple of numbers or NumPy scalars, or of a numeric ndarray.
bool Numbers(const Ref& o, const std::string& what, std::vector<double>* out) {
  out->clear();
  if (IsNdarray(o)) {
    NpyArray a;
    if (!ToArray(o, what, &a) || a.data.empty()) return false;
    *out = a.data;
    return true;
  }
  if (!o || (o->kind != Obj::kList && o->kind != Obj::kTuple)) return false;
  for (const Ref& r : o->items) {
    const NpyValue v = ToValue(r, what);
    if (v.kind != NpyValue::kNumber) return false;
    out->push_back(v.number);
  }
  return true;
}

uint32_t Le32(const std::string& b, size_t at) {
  uint32_t v = 0;
  for (int k = 0; k < 4; ++k)
    v |= static_cast<uint32_t>(static_cast<unsigned char>(b[at + k])) << (8 * k);
  return v;
}

uint32_t Le16(const std::string& b, size_t at) {
  return static_cast<unsigned char>(b[at]) | (static_cast<unsigned char>(b[at + 1]) << 8);
}

std::string Inflate(const std::string& in, size_t out_size, const std::string& what) {
  std::string out(out_size, '\0');
  z_stream z{};
  if (inflateInit2(&z, -MAX_WBITS) != Z_OK) throw IoError(what + ": zlib initialisation failed");
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  z.avail_in = static_cast<uInt>(in.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  const int rc = inflate(&z, Z_FINISH);
  const size_t produced = out.size() - z.avail_out;
  inflateEnd(&z);
  if (rc != Z_STREAM_END || produced != out_size) {
    throw IoError(what + ": corrupt deflate data (zlib code " + std::to_string(rc) + ")");
  }
  return out;
}

}  // namespace

NpyContent ParseNpy(const std::string& b, const std::string& what) {
  const NpyHeader h = ParseHeader(b, what);
  NpyContent c;
  if (h.fortran) throw IoError(what + ": Fortran-order arrays are not supported");
  // Every element takes at least one byte of the file.
  const size_t count = ElementCount(h.shape, b.size(), what);
  if (h.descr.find('O') == std::string::npos) {
    c.array.shape = h.shape;
    std::string descr = h.descr;
    if (descr[0] == '=') descr[0] = '<';
    Decode(b.substr(h.data_offset), descr, count, what, &c.array);
    return c;
  }
  const std::string pickle = b.substr(h.data_offset);  // Unpickler keeps a reference
  Unpickler u(pickle, what);
  const Ref root = u.Run();
  if (!IsNdarray(root) || root->state->items[4]->kind != Obj::kList) {
    throw IoError(what + ": the pickle is not an object array");
  }
  c.is_object = true;
  for (const Ref& d : root->state->items[1]->items) c.shape.push_back(Dimension(d, what));
  for (const Ref& r : root->state->items[4]->items) c.objects.push_back(ToValue(r, what));
  if (c.objects.size() != count) {
    throw IoError(what + ": object array holds " + std::to_string(c.objects.size()) +
                  " elements, its shape " + std::to_string(count));
  }
  return c;
}

NpyArray ReadNpyArray(const std::string& path) {
  NpyContent c = ParseNpy(ReadAll(path), "'" + path + "'");
  if (c.is_object) throw IoError("'" + path + "' holds pickled objects, not a numeric array");
  if (!c.array.strings.empty()) throw IoError("'" + path + "' holds strings, not numbers");
  return std::move(c.array);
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
  const NpyHeader h = ParseHeader(b, "'" + path + "'");
  if (h.descr.find('O') == std::string::npos) {
    throw IoError("'" + path + "' holds a numeric array, not a pickled dict");
  }
  const std::string pickle = b.substr(h.data_offset);
  return ParsePickledArrayDict(pickle, "'" + path + "'");
}

std::map<std::string, std::string> ReadNpzEntries(const std::string& path) {
  const std::string b = ReadAll(path);
  const std::string what = "'" + path + "'";
  // End of central directory: the last "PK\5\6" within the final 64 KiB + 22 bytes.
  size_t eocd = std::string::npos;
  for (size_t k = b.size() >= 22 ? b.size() - 22 : std::string::npos;
       k != std::string::npos && b.size() - k <= 65557;
       k = k == 0 ? std::string::npos : k - 1) {
    if (b.compare(k, 4, "PK\x05\x06") == 0) {
      eocd = k;
      break;
    }
  }
  if (eocd == std::string::npos) throw IoError(what + " is not a .npz (zip) archive");
  const size_t entries = Le16(b, eocd + 10);
  size_t cd = Le32(b, eocd + 16);
  if (Le32(b, eocd + 16) == 0xffffffffu) throw IoError(what + ": ZIP64 archives are not supported");
  std::map<std::string, std::string> out;
  for (size_t e = 0; e < entries; ++e) {
    if (cd + 46 > b.size() || b.compare(cd, 4, "PK\x01\x02") != 0)
      throw IoError(what + ": corrupt zip central directory");
    const uint32_t method = Le16(b, cd + 10), crc = Le32(b, cd + 16);
    const size_t csize = Le32(b, cd + 20), usize = Le32(b, cd + 24);
    const size_t nlen = Le16(b, cd + 28), xlen = Le16(b, cd + 30), clen = Le16(b, cd + 32);
    const size_t local = Le32(b, cd + 42);
    if (cd + 46 + nlen > b.size()) throw IoError(what + ": corrupt zip central directory");
    const std::string name = b.substr(cd + 46, nlen);
    cd += 46 + nlen + xlen + clen;
    const std::string where = what + " entry '" + name + "'";
    if (csize == 0xffffffffu || usize == 0xffffffffu || local == 0xffffffffu)
      throw IoError(where + ": ZIP64 entries are not supported");
    if (local + 30 > b.size() || b.compare(local, 4, "PK\x03\x04") != 0)
      throw IoError(where + ": corrupt local header");
    const size_t data = local + 30 + Le16(b, local + 26) + Le16(b, local + 28);
    if (data + csize > b.size()) throw IoError(where + ": truncated");
    const std::string packed = b.substr(data, csize);
    std::string raw;
    if (method == 0) {
      raw = packed;
    } else if (method == 8) {
      // Deflate expands at most 1032-fold: a larger stated size is corrupt, and is not
      // allocated.
      if (usize / 1032 > csize + 1) throw IoError(where + ": corrupt sizes");
      raw = Inflate(packed, usize, where);
    } else {
      throw IoError(where + ": unsupported zip compression method " + std::to_string(method));
    }
    if (raw.size() != usize) throw IoError(where + ": size mismatch");
    const uLong got =
        crc32(0L, reinterpret_cast<const Bytef*>(raw.data()), static_cast<uInt>(raw.size()));
    if (got != crc) throw IoError(where + ": CRC mismatch (corrupt archive)");
    std::string key = name;
    if (EndsWith(key, ".npy")) key.resize(key.size() - 4);
    out[key] = std::move(raw);
  }
  return out;
}

std::vector<PickledPairEntry> ParsePickledPairDict(const std::string& bytes,
                                                   const std::string& what) {
  Unpickler u(bytes, what);
  const Ref root = u.Run();
  const Ref dict = FindDict(root);
  if (!dict) throw IoError(what + ": the pickle holds no dict");
  std::vector<PickledPairEntry> out;
  for (const auto& [key, value] : dict->dict) {
    PickledPairEntry e;
    if (key->kind != Obj::kTuple || key->items.size() != 2 || key->items[0]->kind != Obj::kInt ||
        key->items[1]->kind != Obj::kInt) {
      throw IoError(what + ": a key of the pair dict is not an (int, int) tuple");
    }
    e.first = key->items[0]->i;
    e.second = key->items[1]->i;
    if (!Numbers(value, what, &e.values)) {
      throw IoError(what + ": the value of pair (" + std::to_string(e.first) + ", " +
                    std::to_string(e.second) + ") is not a sequence of numbers");
    }
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace ness::pose_internal
