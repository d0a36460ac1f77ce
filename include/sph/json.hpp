#pragma once
// A minimal ordered JSON writer for summary.json and time-series headers (no parsing needed).
#include <cmath>
#include <cstdio>
#include <iterator>
#include <list>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace sph {

class Json {
public:
  enum class Kind { Null, Number, Integer, Bool, String, Object, Array };
  Json() = default;
  static Json number(double v) { Json j; j.kind_ = Kind::Number; j.num_ = v; return j; }
  static Json integer(long long v) { Json j; j.kind_ = Kind::Integer; j.int_ = v; return j; }
  static Json boolean(bool v) { Json j; j.kind_ = Kind::Bool; j.int_ = v; return j; }
  static Json string(std::string v) { Json j; j.kind_ = Kind::String; j.str_ = std::move(v); return j; }
  static Json object() { Json j; j.kind_ = Kind::Object; return j; }
  static Json array() { Json j; j.kind_ = Kind::Array; return j; }

  /// Sets (or replaces) a key of an object and returns the stored value.
  Json &set(const std::string &key, Json value) {
    kind_ = Kind::Object;
    for (auto &kv : members_)
      if (kv.first == key) { kv.second = std::move(value); return kv.second; }
    members_.emplace_back(key, std::move(value));
    return members_.back().second;
  }
  Json &set(const std::string &key, double v) { return set(key, number(v)); }
  Json &set(const std::string &key, int v) { return set(key, integer(v)); }
  Json &set(const std::string &key, long v) { return set(key, integer(v)); }
  Json &set(const std::string &key, long long v) { return set(key, integer(v)); }
  Json &set(const std::string &key, bool v) { return set(key, boolean(v)); }
  Json &set(const std::string &key, const char *v) { return set(key, string(v)); }
  Json &set(const std::string &key, const std::string &v) { return set(key, string(v)); }
  /// Returns the object stored at key, creating it if absent.
  Json &child(const std::string &key) {
    for (auto &kv : members_)
      if (kv.first == key) return kv.second;
    return set(key, object());
  }
  void push(Json v) { kind_ = Kind::Array; items_.push_back(std::move(v)); }

  std::string dump(int indent = 2) const {
    std::string out;
    write(out, indent, 0);
    out += '\n';
    return out;
  }

private:
  static void escape(std::string &out, const std::string &s) {
    out += '"';
    for (char c : s) {
      switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else out += c;
      }
    }
    out += '"';
  }
  void write(std::string &out, int indent, int level) const {
    const std::string pad(static_cast<size_t>(indent * (level + 1)), ' ');
    const std::string pad0(static_cast<size_t>(indent * level), ' ');
    char buf[64];
    switch (kind_) {
    case Kind::Null: out += "null"; break;
    case Kind::Number:
      if (!std::isfinite(num_)) out += "null";
      else {
        std::snprintf(buf, sizeof buf, "%.17g", num_);
        out += buf;
      }
      break;
    case Kind::Integer: out += std::to_string(int_); break;
    case Kind::Bool: out += int_ ? "true" : "false"; break;
    case Kind::String: escape(out, str_); break;
    case Kind::Object:
      if (members_.empty()) { out += "{}"; break; }
      out += "{\n";
      for (auto kv = members_.begin(); kv != members_.end(); ++kv) {
        out += pad;
        escape(out, kv->first);
        out += ": ";
        kv->second.write(out, indent, level + 1);
        out += std::next(kv) != members_.end() ? ",\n" : "\n";
      }
      out += pad0 + "}";
      break;
    case Kind::Array:
      if (items_.empty()) { out += "[]"; break; }
      out += "[";
      for (size_t k = 0; k < items_.size(); ++k) {
        items_[k].write(out, indent, level + 1);
        if (k + 1 < items_.size()) out += ", ";
      }
      out += "]";
      break;
    }
  }

  Kind kind_ = Kind::Null;
  double num_ = 0;
  long long int_ = 0;
  std::string str_;
  // a list: references returned by set()/child() stay valid while members are added
  std::list<std::pair<std::string, Json>> members_;
  std::vector<Json> items_;
};

} // namespace sph
