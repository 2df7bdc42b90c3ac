// OpenCV FileStorage XML (`<opencv_storage>`), read by our own parser: OpenCV's reads past its
// buffer on some malformed files (a truncated `<?xml` declaration crashes it), and a user's
// file must never crash the command.
#include <cctype>
#include <string>
#include <vector>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"

#include "calib_yaml_impl.h"

namespace calibformer::io::detail {
namespace fs = std::filesystem;

namespace {
/// Deepest nesting accepted (a calibration file nests two or three levels).
constexpr int kMaxDepth = 32;

struct Element {
  std::string name;
  std::string type_id;  ///< the type_id attribute (opencv-matrix), if any
  std::string text;     ///< the text content, trimmed
  std::vector<Element> children;
};

class XmlReader {
 public:
  XmlReader(const fs::path& path, const std::string& text) : path_(path), s_(text) {}

  Element document() {
    skip_prolog();
    Element root = element(0);
    skip_misc();
    if (pos_ != s_.size()) fail("text after the root element");
    return root;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    size_t line = 1;
    for (size_t i = 0; i < pos_ && i < s_.size(); ++i) line += s_[i] == '\n';
    throw FormatError(
        str(path_.string(), ":", line, ": malformed OpenCV FileStorage XML file: ", what));
  }
  bool at(const char* token) const {
    return s_.compare(pos_, std::string(token).size(), token) == 0;
  }
  void skip_space() {
    while (pos_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[pos_]))) ++pos_;
  }
  /// Skips to just past `end`. @throws FormatError when it never comes.
  void skip_past(const char* end, const char* what) {
    const size_t found = s_.find(end, pos_);
    if (found == std::string::npos) fail(str("an unterminated ", what));
    pos_ = found + std::string(end).size();
  }
  /// Spaces, comments and processing instructions.
  void skip_misc() {
    for (;;) {
      skip_space();
      if (at("<!--")) {
        skip_past("-->", "comment");
      } else if (at("<?")) {
        skip_past("?>", "<? ... ?> declaration");
      } else {
        return;
      }
    }
  }
  void skip_prolog() { skip_misc(); }

  std::string name() {
    const size_t begin = pos_;
    while (pos_ < s_.size() &&
           (std::isalnum(static_cast<unsigned char>(s_[pos_])) || s_[pos_] == '_' ||
            s_[pos_] == '-' || s_[pos_] == '.' || s_[pos_] == ':')) {
      ++pos_;
    }
    if (pos_ == begin) fail("expected an element name");
    return s_.substr(begin, pos_ - begin);
  }

  /// The attributes of a start tag up to its '>' (or "/>"); returns whether it closed itself.
  bool attributes(Element* e) {
    for (;;) {
      skip_space();
      if (pos_ >= s_.size()) fail("an unterminated start tag <" + e->name);
      if (at("/>")) {
        pos_ += 2;
        return true;
      }
      if (s_[pos_] == '>') {
        ++pos_;
        return false;
      }
      const std::string key = name();
      skip_space();
      if (pos_ >= s_.size() || s_[pos_] != '=') fail("expected '=' after attribute " + key);
      ++pos_;
      skip_space();
      if (pos_ >= s_.size() || (s_[pos_] != '"' && s_[pos_] != '\'')) {
        fail("expected a quoted value of attribute " + key);
      }
      const char quote = s_[pos_++];
      const size_t end = s_.find(quote, pos_);
      if (end == std::string::npos) fail("an unterminated value of attribute " + key);
      if (key == "type_id") e->type_id = s_.substr(pos_, end - pos_);
      pos_ = end + 1;
    }
  }

  Element element(int depth) {
    if (depth > kMaxDepth) fail(str("elements nested deeper than ", kMaxDepth));
    if (pos_ >= s_.size() || s_[pos_] != '<') fail("expected an element");
    ++pos_;
    Element e;
    e.name = name();
    if (attributes(&e)) return e;
    for (;;) {
      const size_t text_begin = pos_;
      const size_t lt = s_.find('<', pos_);
      if (lt == std::string::npos) fail("no end tag </" + e.name + ">");
      e.text += s_.substr(text_begin, lt - text_begin);
      pos_ = lt;
      if (at("<!--")) {
        skip_past("-->", "comment");
      } else if (at("</")) {
        pos_ += 2;
        if (name() != e.name) fail("an end tag that does not close <" + e.name + ">");
        skip_space();
        if (pos_ >= s_.size() || s_[pos_] != '>') fail("an unterminated end tag </" + e.name);
        ++pos_;
        break;
      } else {
        e.children.push_back(element(depth + 1));
      }
    }
    const size_t first = e.text.find_first_not_of(" \t\r\n");
    e.text = first == std::string::npos
                 ? std::string()
                 : e.text.substr(first, e.text.find_last_not_of(" \t\r\n") - first + 1);
    return e;
  }

  const fs::path& path_;
  const std::string& s_;
  size_t pos_ = 0;
};

std::vector<std::string> tokens(const std::string& text) {
  std::vector<std::string> out;
  size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    const size_t begin = i;
    while (i < text.size() && !std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    if (i > begin) out.push_back(text.substr(begin, i - begin));
  }
  return out;
}

/// As cv::FileStorage presents it: children make a map (a sequence when all are named "_"),
/// text of several whitespace-separated values a sequence (a matrix's data), else a scalar.
YAML::Node to_yaml(const Element& e) {
  if (!e.children.empty()) {
    bool sequence = true;
    for (const auto& c : e.children) sequence = sequence && c.name == "_";
    YAML::Node node(sequence ? YAML::NodeType::Sequence : YAML::NodeType::Map);
    for (const auto& c : e.children) {
      if (sequence) {
        node.push_back(to_yaml(c));
      } else {
        node[c.name] = to_yaml(c);
      }
    }
    return node;
  }
  std::string text = e.text;
  if (text.size() >= 2 && text.front() == '"' && text.back() == '"') {
    return YAML::Node(text.substr(1, text.size() - 2));
  }
  const auto values = tokens(text);
  if (values.size() > 1 || e.name == "data") {
    YAML::Node seq(YAML::NodeType::Sequence);
    for (const auto& v : values) seq.push_back(YAML::Node(v));
    return seq;
  }
  return values.empty() ? YAML::Node(YAML::NodeType::Null) : YAML::Node(values.front());
}
}  // namespace

YAML::Node parse_opencv_xml(const fs::path& path, const std::string& text) {
  const Element root = XmlReader(path, text).document();
  if (root.name != "opencv_storage") {
    throw FormatError(str(path.string(), ": the XML root element is <", root.name,
                          ">, expected <opencv_storage> (an OpenCV FileStorage file)"));
  }
  YAML::Node map(YAML::NodeType::Map);
  for (const auto& c : root.children) map[c.name] = to_yaml(c);
  return map;
}

}  // namespace calibformer::io::detail
