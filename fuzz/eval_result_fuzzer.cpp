// SPDX-License-Identifier: MIT
// Fuzzes the evaluation result JSON that `ness report` reads; a result that parses is written
// back and must parse again to the same JSON.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "ness/eval/eval_result.hpp"

#include "fuzz/fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  ness::EvalResult result;
  if (!ness::fuzz::Parses([&] { result = ness::ParseEvalResult(text, "fuzz.json"); })) return 0;
  const std::string once = ness::ToJson(result);
  const std::string twice = ness::ToJson(ness::ParseEvalResult(once, "fuzz.json (rewritten)"));
  if (once != twice) std::abort();
  return 0;
}
