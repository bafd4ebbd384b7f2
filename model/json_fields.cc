#include "model/json_fields.h"

#include <utility>

namespace qcar::model {
namespace {

using nlohmann::json;

// Builds a json value like nlohmann's own parser, but keeps the byte position
// of any error (number overflow included, which the stock parser throws
// without one) and rejects duplicate keys, which it would silently resolve to
// the last. Implements nlohmann's SAX interface.
class StrictJsonBuilder {
 public:
  bool null() { return Add(nullptr); }
  bool boolean(bool value) { return Add(value); }
  bool number_integer(json::number_integer_t value) { return Add(value); }
  bool number_unsigned(json::number_unsigned_t value) { return Add(value); }
  bool number_float(json::number_float_t value, const std::string& /*text*/) { return Add(value); }
  bool string(std::string& value) { return Add(std::move(value)); }
  bool binary(json::binary_t& value) { return Add(json::binary(std::move(value))); }
  bool start_object(std::size_t /*size*/) { return Open(json::object()); }
  bool start_array(std::size_t /*size*/) { return Open(json::array()); }
  bool end_object() { return Close(); }
  bool end_array() { return Close(); }

  bool key(std::string& name) {
    Container& object = open_.back();
    if (object.value->contains(name)) {
      duplicate_key_ = Member(object.path, name);
      return false;
    }
    object.key = name;
    return true;
  }

  bool parse_error(std::size_t position, const std::string& /*token*/,
                   const json::exception& error) {
    error_position_ = position;
    error_message_ = error.what();
    return false;
  }

  json& root() { return root_; }
  const std::string& duplicate_key() const { return duplicate_key_; }
  std::size_t error_position() const { return error_position_; }
  const std::string& error_message() const { return error_message_; }

 private:
  struct Container {
    json* value;
    std::string path;
    std::string key;  // the object key whose value comes next
  };

  std::string NextPath() const {
    if (open_.empty()) return "";
    const Container& parent = open_.back();
    return parent.value->is_array() ? Element(parent.path, parent.value->size())
                                    : Member(parent.path, parent.key);
  }

  // Pointers stay valid: only the innermost open container grows.
  json* Insert(json value) {
    if (open_.empty()) {
      root_ = std::move(value);
      return &root_;
    }
    Container& parent = open_.back();
    if (parent.value->is_array()) {
      parent.value->push_back(std::move(value));
      return &parent.value->back();
    }
    return &((*parent.value)[parent.key] = std::move(value));
  }

  bool Add(json value) {
    Insert(std::move(value));
    return true;
  }

  bool Open(json container) {
    std::string path = NextPath();
    open_.push_back({Insert(std::move(container)), std::move(path), ""});
    return true;
  }

  bool Close() {
    open_.pop_back();
    return true;
  }

  json root_;
  std::vector<Container> open_;
  std::string duplicate_key_;
  std::size_t error_position_ = 0;
  std::string error_message_;
};

// nlohmann reports 1-based byte positions; people want lines.
int LineOfPosition(const std::string& text, std::size_t position) {
  const std::size_t end = std::min(position == 0 ? 0 : position - 1, text.size());
  return 1 + static_cast<int>(
                 std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(end), '\n'));
}

// "[json.exception.parse_error.101] parse error at line 3, column 1: syntax
// error ..." -> "syntax error ...": the location is reported our way.
std::string JsonErrorText(std::string message) {
  const std::size_t tag_end = message.find("] ");
  if (message.rfind("[json.exception.", 0) == 0 && tag_end != std::string::npos) {
    message.erase(0, tag_end + 2);
  }
  if (message.rfind("parse error at line ", 0) == 0) {
    const std::size_t colon = message.find(": ");
    if (colon != std::string::npos) message.erase(0, colon + 2);
  }
  return message;
}


}  // namespace

std::string Member(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

std::string Element(const std::string& path, std::size_t index) {
  return path + "[" + std::to_string(index) + "]";
}

// What was found instead, for messages: "null", "the string \"5\"", ...
std::string Describe(const json& value) {
  if (value.is_number_float() && !std::isfinite(value.get<double>())) return "a non-finite number";
  if (value.is_number()) return "the number " + value.dump();
  if (value.is_string()) return "the string " + value.dump();
  return value.type_name();
}

json ParseJsonStrictly(const std::string& text, const std::string& path) {
  StrictJsonBuilder builder;
  if (json::sax_parse(text, &builder)) return std::move(builder.root());
  if (!builder.duplicate_key().empty()) {
    throw InputError(path, 0, builder.duplicate_key(), "duplicate field");
  }
  throw InputError(path, LineOfPosition(text, builder.error_position()), "",
                   "invalid JSON: " + JsonErrorText(builder.error_message()));
}

}  // namespace qcar::model
