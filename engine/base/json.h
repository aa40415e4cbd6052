// A small streaming JSON writer with deterministic number formatting (17 significant digits,
// shortest round-trip form), so report.json is byte-identical across runs and thread counts.
// Non-finite numbers are written as null only where the caller asks (NumberOrNull); report
// fields are finite by construction.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace flashcov {

std::string FormatNumber(double x);  // shortest repr that round-trips (%.17g fallback)

class JsonWriter {
 public:
  explicit JsonWriter(int indent = 2) : indent_(indent) {}

  JsonWriter& BeginObject();
  JsonWriter& EndObject();
  JsonWriter& BeginArray();
  JsonWriter& EndArray();
  JsonWriter& Key(std::string_view k);
  JsonWriter& String(std::string_view s);
  JsonWriter& Number(double x);        // must be finite
  JsonWriter& NumberOrNull(double x);  // null for NaN and ±∞
  JsonWriter& Int(long long x);
  JsonWriter& Bool(bool b);
  JsonWriter& Null();
  JsonWriter& Raw(std::string_view json);  // an already formatted value
  JsonWriter& NumberArray(const double* x, std::size_t n);

  const std::string& str() const { return out_; }

 private:
  void BeforeValue();
  void AppendQuoted(std::string_view s);
  void Newline();
  std::string out_;
  struct Level {
    bool array;
    int count;
  };
  std::vector<Level> stack_;
  bool after_key_ = false;
  int indent_;
};

}  // namespace flashcov
