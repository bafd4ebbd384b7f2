#include "model/strict_json.h"

#include <algorithm>
#include <iterator>
#include <utility>
#include <vector>

#include "model/error.h"

namespace qcar::model {
namespace {

using nlohmann::json;

// A pointer into the text that also records how far nlohmann's lexer has
// read, so that SAX events (which carry no position) can name a line.
class TrackingIterator {
 public:
  using iterator_category = std::input_iterator_tag;
  using value_type = char;
  using difference_type = std::ptrdiff_t;
  using pointer = const char*;
  using reference = const char&;

  TrackingIterator(const char* at, const char** furthest) : at_(at), furthest_(furthest) {}
  reference operator*() const { return *at_; }
  TrackingIterator& operator++() {
    *furthest_ = ++at_;
    return *this;
  }
  TrackingIterator operator++(int) {
    TrackingIterator before = *this;
    ++*this;
    return before;
  }
  bool operator==(const TrackingIterator& other) const { return at_ == other.at_; }
  bool operator!=(const TrackingIterator& other) const { return at_ != other.at_; }

 private:
  const char* at_;
  const char** furthest_;
};

// Builds a json value like nlohmann's own parser (its SAX interface), but
// rejects duplicate keys and nesting beyond kMaxJsonDepth, and keeps what is
// needed to say where a failure is. Field paths are built only on failure,
// from the stack of open containers, so the cost stays linear in the input.
class StrictJsonBuilder {
 public:
  struct Failure {
    std::size_t position = 0;  // bytes read when it happened (1-based end)
    std::string field;
    std::string message;
  };

  explicit StrictJsonBuilder(const char* const* furthest, const char* begin)
      : furthest_(furthest), begin_(begin) {}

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
      return Fail(JsonMember(PathOfInnermost(), name), "duplicate field (a key may appear once per object)");
    }
    object.key = std::move(name);
    return true;
  }

  bool parse_error(std::size_t position, const std::string& token, const json::exception& error) {
    failure_.position = position;
    if (error.id == 406) {  // out_of_range.406: a number beyond double's range
      failure_.field = PathOfNextValue();
      failure_.message = "number overflow: " + token + " is beyond the range of a double (about 1.8e308)";
    } else {
      failure_.message = "invalid JSON: " + JsonErrorText(error.what());
    }
    return false;
  }

  json& root() { return root_; }
  const Failure& failure() const { return failure_; }

 private:
  struct Container {
    json* value;
    std::string key;  // for an object: the key whose value comes next
  };

  // "[json.exception.parse_error.101] parse error at line 3, column 1: syntax
  // error ..." -> "syntax error ...": the location is reported our way.
  static std::string JsonErrorText(std::string message) {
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

  bool Fail(std::string field, std::string message) {
    failure_.position = static_cast<std::size_t>(*furthest_ - begin_);
    failure_.field = std::move(field);
    failure_.message = std::move(message);
    return false;
  }

  // The field path through the first `depth` open containers: in each, the
  // slot last filled (only the innermost container grows, so that is the
  // slot leading to the next one), or in the innermost, with
  // `next_in_innermost`, the slot about to be filled.
  std::string PathThrough(std::size_t depth, bool next_in_innermost) const {
    std::string path;
    for (std::size_t i = 0; i < depth; ++i) {
      const Container& c = open_[i];
      if (c.value->is_array()) {
        const std::size_t size = c.value->size();
        path = JsonElement(path, next_in_innermost && i + 1 == depth ? size : size - 1);
      } else {
        path = JsonMember(path, c.key);
      }
    }
    return path;
  }
  std::string PathOfInnermost() const { return open_.empty() ? "" : PathThrough(open_.size() - 1, false); }
  std::string PathOfNextValue() const { return PathThrough(open_.size(), true); }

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
    if (open_.size() >= static_cast<std::size_t>(kMaxJsonDepth)) {
      return Fail(PathOfNextValue(), "nested deeper than " + std::to_string(kMaxJsonDepth) +
                                         " levels (qcar files need a handful)");
    }
    open_.push_back({Insert(std::move(container)), ""});
    return true;
  }

  bool Close() {
    open_.pop_back();
    return true;
  }

  const char* const* furthest_;
  const char* begin_;
  json root_;
  std::vector<Container> open_;
  Failure failure_;
};

// Bytes read (1-based end position) -> the line of the last byte read.
int LineOfPosition(const std::string& text, std::size_t position) {
  const std::size_t end = std::min(position == 0 ? 0 : position - 1, text.size());
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(end), '\n'));
}

}  // namespace

std::string JsonMember(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

std::string JsonElement(const std::string& path, std::size_t index) {
  return path + "[" + std::to_string(index) + "]";
}

json ParseJsonStrictly(const std::string& text, const std::string& file) {
  const char* furthest = text.data();
  StrictJsonBuilder builder(&furthest, text.data());
  const TrackingIterator first(text.data(), &furthest);
  const TrackingIterator last(text.data() + text.size(), &furthest);
  if (json::sax_parse(first, last, &builder)) return std::move(builder.root());
  const StrictJsonBuilder::Failure& failure = builder.failure();
  throw InputError(file, LineOfPosition(text, failure.position), failure.field, failure.message);
}

}  // namespace qcar::model
