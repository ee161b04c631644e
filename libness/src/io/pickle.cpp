// SPDX-License-Identifier: MIT
// The pickle interpreter: a stack machine over the opcodes of protocols 2-5, then conversions of
// its objects (ndarray reconstructions, NumPy scalars, dicts) to the decoded .npy forms.
#include "libness/src/io/pickle.hpp"

#include <climits>
#include <cstdint>
#include <cstring>
#include <memory>
#include <set>
#include <sstream>

#include "ness/error.hpp"

namespace ness::io {
namespace {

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

// A numeric ndarray object -> DecodedNpyArray; returns false for object arrays.
bool ToArray(const Ref& o, const std::string& what, DecodedNpyArray* out) {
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
  const size_t count = NpyElementCount(out->shape, raw.size(), what);
  DecodeNpyElements(raw, order + code, count, what, out);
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
  DecodedNpyArray a;
  DecodeNpyElements(raw, "<" + dtype->args->items[0]->s, 1, what, &a);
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
    DecodedNpyArray a;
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

}  // namespace

NpyContent ParsePickledObjectArray(const std::string& bytes, const std::string& what) {
  Unpickler u(bytes, what);
  const Ref root = u.Run();
  if (!IsNdarray(root) || root->state->items[4]->kind != Obj::kList) {
    throw IoError(what + ": the pickle is not an object array");
  }
  NpyContent c;
  c.is_object = true;
  for (const Ref& d : root->state->items[1]->items) c.shape.push_back(Dimension(d, what));
  for (const Ref& r : root->state->items[4]->items) c.objects.push_back(ToValue(r, what));
  return c;
}

std::map<std::string, DecodedNpyArray> ParsePickledArrayDict(const std::string& bytes,
                                                             const std::string& what) {
  Unpickler u(bytes, what);
  const Ref root = u.Run();
  const Ref dict = FindDict(root);
  if (!dict) throw IoError(what + ": the pickle holds no dict");
  std::map<std::string, DecodedNpyArray> out;
  for (const auto& [key, value] : dict->dict) {
    if (key->kind != Obj::kStr || !IsNdarray(value)) continue;
    DecodedNpyArray a;
    if (ToArray(value, what, &a)) out[key->s] = std::move(a);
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

}  // namespace ness::io
