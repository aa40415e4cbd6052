#include "engine/base/json.h"

#include <charconv>
#include <cmath>
#include <cstdio>

#include "sensors/error.h"

namespace flashcov {

std::string FormatNumber(double x) {
  FLASHCOV_CHECK(std::isfinite(x));
  if (x == 0) return "0";
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, x);  // shortest round-trip
  return std::string(buf, res.ptr);
}

void JsonWriter::Newline() {
  if (indent_ <= 0) return;
  out_ += '\n';
  out_.append(stack_.size() * static_cast<std::size_t>(indent_), ' ');
}

void JsonWriter::BeforeValue() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (!stack_.empty()) {
    if (stack_.back().count++ > 0) out_ += ',';
    Newline();
  }
}

JsonWriter& JsonWriter::BeginObject() {
  BeforeValue();
  out_ += '{';
  stack_.push_back({false, 0});
  return *this;
}

JsonWriter& JsonWriter::EndObject() {
  const bool empty = stack_.back().count == 0;
  stack_.pop_back();
  if (!empty) Newline();
  out_ += '}';
  if (stack_.empty()) out_ += '\n';
  return *this;
}

JsonWriter& JsonWriter::BeginArray() {
  BeforeValue();
  out_ += '[';
  stack_.push_back({true, 0});
  return *this;
}

JsonWriter& JsonWriter::EndArray() {
  const bool empty = stack_.back().count == 0;
  stack_.pop_back();
  if (!empty) Newline();
  out_ += ']';
  return *this;
}

JsonWriter& JsonWriter::Key(std::string_view k) {
  BeforeValue();
  AppendQuoted(k);
  out_ += indent_ > 0 ? ": " : ":";
  after_key_ = true;
  return *this;
}

JsonWriter& JsonWriter::String(std::string_view s) {
  BeforeValue();
  AppendQuoted(s);
  return *this;
}

void JsonWriter::AppendQuoted(std::string_view s) {
  std::string esc;
  esc.reserve(s.size() + 2);
  esc += '"';
  for (char ch : s) {
    const unsigned char c = static_cast<unsigned char>(ch);
    switch (ch) {
      case '"':
        esc += "\\\"";
        break;
      case '\\':
        esc += "\\\\";
        break;
      case '\n':
        esc += "\\n";
        break;
      case '\t':
        esc += "\\t";
        break;
      case '\r':
        esc += "\\r";
        break;
      default:
        if (c < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", c);
          esc += b;
        } else {
          esc += ch;
        }
    }
  }
  esc += '"';
  out_ += esc;
}

JsonWriter& JsonWriter::Number(double x) {
  BeforeValue();
  out_ += FormatNumber(x);
  return *this;
}

JsonWriter& JsonWriter::NumberOrNull(double x) {
  if (!std::isfinite(x)) return Null();
  return Number(x);
}

JsonWriter& JsonWriter::Int(long long x) {
  BeforeValue();
  out_ += std::to_string(x);
  return *this;
}

JsonWriter& JsonWriter::Bool(bool b) {
  BeforeValue();
  out_ += b ? "true" : "false";
  return *this;
}

JsonWriter& JsonWriter::Null() {
  BeforeValue();
  out_ += "null";
  return *this;
}

JsonWriter& JsonWriter::Raw(std::string_view json) {
  BeforeValue();
  out_ += json;
  return *this;
}

JsonWriter& JsonWriter::NumberArray(const double* x, std::size_t n) {
  BeforeValue();  // a compact one-line array
  out_ += '[';
  for (std::size_t i = 0; i < n; ++i) {
    if (i) out_ += ", ";
    out_ += FormatNumber(x[i]);
  }
  out_ += ']';
  return *this;
}

}  // namespace flashcov
