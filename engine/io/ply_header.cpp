#include "io/ply_header.h"

#include <sstream>
#include <stdexcept>

namespace pipeslam {

int PlyTypeSize(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32")
    return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

PlyHeader ParsePlyHeader(const std::string& head, const std::string& where) {
  if (head.rfind("ply", 0) != 0 || (head.size() > 3 && head[3] != '\n' && head[3] != '\r')) {
    throw std::runtime_error(where + "not a PLY file (no 'ply' magic)");
  }
  const std::size_t end = head.find("\nend_header");
  if (end == std::string::npos) {
    throw std::runtime_error(where + "PLY header has no end_header line in its first " +
                             std::to_string(kPlyHeaderLimit / 1024) + " KB");
  }
  PlyHeader header;
  const std::size_t body = head.find('\n', end + 1);
  header.body_offset = body == std::string::npos ? head.size() : body + 1;
  std::istringstream lines(head.substr(0, end));
  std::string line;
  while (std::getline(lines, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string key;
    words >> key;
    if (key == "format") {
      words >> header.format;
    } else if (key == "element") {
      PlyElement e;
      words >> e.name >> e.count;
      if (!words) throw std::runtime_error(where + "PLY element line '" + line + "' has no count");
      header.elements.push_back(e);
    } else if (key == "property") {
      if (header.elements.empty()) {
        throw std::runtime_error(where + "PLY property line '" + line +
                                 "' comes before any element");
      }
      PlyProperty p;
      words >> p.type;
      if (p.type == "list") words >> p.count_type >> p.type;
      words >> p.name;
      if (!words || PlyTypeSize(p.type) == 0 ||
          (!p.count_type.empty() && PlyTypeSize(p.count_type) == 0)) {
        throw std::runtime_error(where + "PLY property '" + p.name + "' of element '" +
                                 header.elements.back().name + "' has an unknown type");
      }
      header.elements.back().properties.push_back(p);
    }
  }
  if (header.format.empty()) throw std::runtime_error(where + "PLY header has no format line");
  return header;
}

}  // namespace pipeslam
